%YAML:1.0
---
image_width: 2048
image_height: 1536
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: f
   data: [ 1650.5, 0.25, 1024.1, 0., 1651.2, 767.8, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 8
   dt: d
   data: [ 0.1, -0.05, 0.001, 0.002, 0.01, 0.08, -0.04, 0.005 ]

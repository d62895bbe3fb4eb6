defrecon_module(geometry
  SOURCES camera.cc mesh.cc mesh_io.cc rigid_pose.cc
  DEPS defrecon_util Eigen3::Eigen opencv_core opencv_imgproc opencv_calib3d)

defrecon_module(results
  SOURCES camera_json.cc surface.cc ground_truth.cc
  DEPS defrecon_geometry opencv_imgcodecs)

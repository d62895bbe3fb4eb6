defrecon_module(results
  SOURCES camera_json.cc surface.cc ground_truth.cc result_file.cc evaluation.cc
  DEPS defrecon_geometry defrecon_imageio)

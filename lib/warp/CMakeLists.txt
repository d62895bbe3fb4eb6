defrecon_module(warp
  SOURCES tps_warp.cc warp_file.cc matching.cc outlier_rejection.cc
  DEPS defrecon_objectdb defrecon_geometry defrecon_features defrecon_util opencv_flann)

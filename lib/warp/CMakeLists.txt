defrecon_module(warp
  SOURCES tps_warp.cc
  DEPS defrecon_objectdb defrecon_geometry defrecon_features defrecon_util opencv_flann)

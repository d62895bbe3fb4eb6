defrecon_module(warp
  SOURCES tps_warp.cc warp_file.cc matching.cc guided_matching.cc outlier_rejection.cc detect.cc
          warp_batch.cc
  DEPS defrecon_recognition defrecon_objectdb defrecon_geometry defrecon_features defrecon_util
       opencv_flann opencv_imgproc TBB::tbb
  TEST_DEPS defrecon_objects defrecon_synthesis defrecon_results)

defrecon_module(reconstruction
  SOURCES object_reconstruction.cc photo_reconstruction.cc overlay.cc batch_summary.cc
  DEPS defrecon_sft defrecon_warp defrecon_results defrecon_objectdb opencv_calib3d opencv_imgproc
  TEST_DEPS defrecon_objects)

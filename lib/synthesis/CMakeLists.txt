defrecon_module(synthesis
  SOURCES renderer.cc scene.cc random_scene.cc
  DEPS defrecon_results defrecon_model defrecon_geometry TBB::tbb opencv_imgproc
  TEST_DEPS defrecon_objects)

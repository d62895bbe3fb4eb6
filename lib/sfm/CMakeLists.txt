defrecon_module(sfm
  SOURCES colmap_database.cc colmap_runner.cc sparse_model.cc sfm_template.cc
          template_accuracy.cc object_template.cc view_matching.cc
  DEPS defrecon_objects defrecon_objectdb defrecon_features defrecon_meshing defrecon_results
       TBB::tbb
  TEST_DEPS defrecon_synthesis)

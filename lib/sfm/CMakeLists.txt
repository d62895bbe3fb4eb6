defrecon_module(sfm
  SOURCES colmap_database.cc colmap_runner.cc sparse_model.cc sfm_template.cc
  DEPS defrecon_objects defrecon_objectdb defrecon_features TBB::tbb)

defrecon_module(recognition
  SOURCES hypotheses_file.cc
  DEPS defrecon_objectdb defrecon_features defrecon_geometry TBB::tbb)

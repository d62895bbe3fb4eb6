defrecon_module(recognition
  SOURCES hypotheses_file.cc vocab_tree.cc inverted_index.cc index_file.cc recognition_index.cc
          photo_recognizer.cc word_matcher.cc
  DEPS defrecon_results defrecon_objectdb defrecon_features defrecon_geometry TBB::tbb)

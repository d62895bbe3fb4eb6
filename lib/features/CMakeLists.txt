defrecon_module(features
  SOURCES features.cc sift_extractor.cc feature_file.cc descriptor_forest.cc
  DEPS defrecon_util defrecon_imageio Eigen3::Eigen opencv_core opencv_imgproc opencv_features2d)

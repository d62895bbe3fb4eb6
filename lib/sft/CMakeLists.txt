defrecon_module(sft
  SOURCES isometric_sft.cc refinement.cc
  DEPS defrecon_geometry Ceres::ceres Eigen3::Eigen TBB::tbb)

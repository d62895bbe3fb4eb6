defrecon_module(sft
  SOURCES isometric_sft.cc continuation.cc refinement.cc deformation_model.cc rolled_start.cc photometric.cc
          isometric_model.cc extensible_model.cc conformal_model.cc relief_model.cc
          rigid_model.cc
  DEPS defrecon_geometry defrecon_model Ceres::ceres Eigen3::Eigen TBB::tbb opencv_calib3d opencv_imgproc)

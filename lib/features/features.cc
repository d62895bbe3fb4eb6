#include "features/features.h"

namespace defrecon {

Features SelectFeatures(const Features& features, const std::vector<int>& keep) {
  Features out;
  out.image_width = features.image_width;
  out.image_height = features.image_height;
  out.keypoints.reserve(keep.size());
  out.descriptors.resize(static_cast<Eigen::Index>(keep.size()), kDescriptorDim);
  for (size_t i = 0; i < keep.size(); ++i) {
    out.keypoints.push_back(features.keypoints[keep[i]]);
    out.descriptors.row(static_cast<Eigen::Index>(i)) = features.descriptors.row(keep[i]);
  }
  return out;
}

}  // namespace defrecon

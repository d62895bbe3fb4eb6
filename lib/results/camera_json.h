#pragma once

#include <string>

#include "geometry/camera.h"
#include "util/json_io.h"

namespace defrecon {

// The camera as result.json and ground_truth.json hold it:
// {width, height, K: 3x3 rows, distortion: [...], source}.
Json CameraToJson(const Camera& camera);
// `where` is the file, `field` the path of the camera object in it, for error messages.
Camera CameraFromJson(const Json& j, const std::string& where, const std::string& field);

// Helpers for the readers of this module: fixed-size numeric arrays and matrices.
Eigen::VectorXd JsonVector(const Json& j, const std::string& where, const std::string& field,
                           int size);  // size < 0: any length
Eigen::Matrix3d JsonMatrix3(const Json& j, const std::string& where, const std::string& field);
Json MatrixToJson(const Eigen::Matrix3d& m);

}  // namespace defrecon

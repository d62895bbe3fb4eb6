#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "model/object_model.h"

namespace defrecon {

// COLMAP camera of a non-developable object's views.
struct ManifestCamera {
  std::string model;  // COLMAP model name
  int width = 0, height = 0;
  std::vector<double> params;
};

// OBJECTS/<name>/object.json, validated (schemas/object.schema.json).
struct ObjectManifest {
  std::filesystem::path file;    // the object.json
  std::filesystem::path folder;  // its folder; images are relative to it
  std::string text;              // the file as read
  std::string name;
  ObjectKind kind = ObjectKind::kDevelopable;
  std::string material;
  Deformation deformation;
  std::string notes;
  std::vector<std::string> images;
  // developable
  Eigen::Vector2d size_mm = Eigen::Vector2d::Zero();
  std::optional<std::array<Eigen::Vector2d, 4>> corners_px;  // TL, TR, BR, BL
  // non-developable
  double extent_mm = 0;
  std::optional<ManifestCamera> camera;

  std::filesystem::path ImagePath(size_t i) const { return folder / images.at(i); }
};

// Reads and validates; `path` is the object.json or its folder. Every failure names the file,
// the field and what was expected.
ObjectManifest ReadManifest(const std::filesystem::path& path);

// Validates a parsed manifest text (the checks of ReadManifest without the image files).
ObjectManifest ParseManifest(const std::string& text, const std::filesystem::path& file,
                             bool check_files);

// True when the four points, in order, form a convex quadrilateral turning clockwise in
// image coordinates (y down), as TL, TR, BR, BL do.
bool IsConvexClockwiseQuad(const std::array<Eigen::Vector2d, 4>& q);

// The record stored in the database for this manifest (hashes of the manifest and images).
ObjectRecord MakeObjectRecord(const ObjectManifest& manifest);

// The names of the object folders (those with an object.json) in `objects_dir`. Fails naming
// it when it is not a folder.
std::set<std::string> ObjectFolderNames(const std::filesystem::path& objects_dir);

// What 'objectdb prune' removes: the names of `records` without an object folder among
// `folders` (ObjectFolderNames of `objects_dir`). An empty or mistyped folder would remove
// everything, so a folder without any object folder is refused while there is a record to
// remove.
std::vector<std::string> ObjectsWithoutFolder(const std::vector<ObjectRecord>& records,
                                              const std::set<std::string>& folders,
                                              const std::filesystem::path& objects_dir);

}  // namespace defrecon

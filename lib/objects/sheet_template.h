#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "features/sift_extractor.h"
#include "model/object_model.h"
#include "objects/manifest.h"
#include "objects/template_files.h"

namespace defrecon {

// A developable object's flat template: the photo rectified to the sheet, and its features.
// Rectified pixel (x, y) (centres at integers) covers template point
// (u, v) = ((x + 0.5) / px_per_mm, (y + 0.5) / px_per_mm) millimetres.
struct SheetTemplate {
  cv::Mat rectified;  // BGR
  double px_per_mm = 1.0;
  Eigen::Matrix3d photo_to_rectified = Eigen::Matrix3d::Identity();
  Features features;  // in rectified pixels
};

struct SheetOptions {
  double px_per_mm = 0;  // 0: keep about the photo's own resolution
  int max_rectified_size = 4000;
  int min_features = 50;  // fewer is an error: the object could not be recognised
  SiftOptions sift;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// The homography taking photo pixels to rectified pixels for the sheet corners `corners`
// (TL, TR, BR, BL, photo pixels) of a W x H mm sheet at `px_per_mm`.
Eigen::Matrix3d SheetHomography(const std::array<Eigen::Vector2d, 4>& corners,
                                const Eigen::Vector2d& size_mm, double px_per_mm);

// Rectifies `photo` (corners from the manifest, else the whole photo) and extracts features.
// `where` names the photo in errors.
SheetTemplate BuildSheetTemplate(const cv::Mat& photo, const ObjectManifest& manifest,
                                 const SheetOptions& options, const std::string& where);

inline Eigen::Vector2d RectifiedPixelToMm(double x, double y, double px_per_mm) {
  return {(x + 0.5) / px_per_mm, (y + 0.5) / px_per_mm};
}

// The database entry of a developable object: a regular grid mesh of the sheet with about
// `target_vertices` vertices (or `spacing_mm` when > 0), P = T, features located on faces.
ObjectEntry MakeSheetEntry(const ObjectRecord& record, const Eigen::Vector2d& size_mm,
                           const Features& rectified_features, double px_per_mm, double spacing_mm,
                           int target_vertices, std::optional<ObjectTexture> texture);

// Builds the template folder `dir` (WORK/<name>/: template.json from `description` plus the
// figures, features.feat, rectified.jpg) of a developable object from its photo, in a
// temporary sibling swapped in at the end, so a failure leaves any previous folder as it
// was. Fails naming the manifest when its corners lie far outside the photo. Returns a
// one-line summary.
std::string BuildSheetTemplateFolder(const ObjectManifest& manifest, const SheetOptions& options,
                                     const std::string& recipe, const std::filesystem::path& dir,
                                     TemplateDescription description);

// The database entry of a developable object from its template folder (`description` read
// from it): MakeSheetEntry on its features, with the rectified sheet as the texture. Fails
// when no feature lies on the sheet.
ObjectEntry MakeSheetEntryFromTemplate(const TemplateDescription& description, double spacing_mm,
                                       int target_vertices);

}  // namespace defrecon

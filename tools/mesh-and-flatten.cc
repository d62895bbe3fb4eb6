// mesh-and-flatten: WORK/<name>/ -> the object's mesh T, parameterization P and located
// features, written into the object database in one transaction per object.
#include <tbb/parallel_for.h>

#include "common/tool_main.h"
#include "meshing/surface_entry.h"
#include "objectdb/object_database.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"

using namespace defrecon;

namespace {

struct Options {
  std::vector<std::string> templates;
  std::string db;
  std::string stamp;
  EntryOptions entry;
};

ObjectEntry BuildEntry(const fs::path& dir, const Options& o) {
  std::string summary;
  ObjectEntry e = MakeEntryFromTemplate(dir, o.entry, &summary);
  if (!summary.empty()) Info("mesh-and-flatten: " + e.record.name + ": " + summary);
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  return RunTool(
      "mesh-and-flatten",
      "Meshes each template built by sfm-template (WORK/<name>/), flattens it to its "
      "parameterization (non-developable: CGAL surface reconstruction, remeshing and LSCM "
      "conformal flattening), locates its features on the mesh, and writes the object into the "
      "database, replacing an object of the same name atomically.",
      argc, argv,
      [&](CLI::App& app) {
        app.add_option("templates", o.templates, "Template folders WORK/<name>/")
            ->required()
            ->check(CLI::ExistingDirectory);
        app.add_option("--db", o.db, "Object database (created when missing)")->required();
        app.add_option("--stamp", o.stamp,
                       "After the commit, touch WORK/<name>/STAMP for every object written "
                       "(pipelines use it to tell which templates are in the database)");
        app.add_option("--spacing-mm", o.entry.spacing_mm,
                       "Vertex spacing of a developable sheet's grid (0: from --vertices)")
            ->capture_default_str();
        app.add_option("--vertices", o.entry.target_vertices, "Target vertex count of the mesh")
            ->capture_default_str()
            ->check(CLI::Range(4, 1000000));
        app.add_option("--sliver-angle", o.entry.surface.min_angle_deg,
                       "Non-developable: raw reconstruction faces with a smaller angle (degrees) "
                       "are dropped before hole filling")
            ->capture_default_str();
        app.add_option("--spike-factor", o.entry.surface.spike_factor,
                       "Non-developable: interior vertices this many median offsets off their "
                       "neighbours' plane move to their centroid (0: keep them)")
            ->capture_default_str()
            ->check(kAtLeastZero);
      },
      [&]() {
        o.entry.Check();
        Progress progress("mesh-and-flatten", o.templates.size());
        std::vector<std::optional<ObjectEntry>> entries(o.templates.size());
        std::vector<std::string> errors(o.templates.size());
        tbb::parallel_for(size_t{0}, o.templates.size(), [&](size_t i) {
          try {
            entries[i] = BuildEntry(o.templates[i], o);
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
          progress.Step();
        });
        // Opened only now, so a run whose templates all fail creates no database. All the
        // objects go in in one transaction: one commit (and fsync) per run, not per object.
        std::vector<const ObjectEntry*> built;
        std::vector<size_t> built_index;
        for (size_t i = 0; i < entries.size(); ++i)
          if (entries[i]) {
            built.push_back(&*entries[i]);
            built_index.push_back(i);
          }
        if (!built.empty()) {
          try {
            ObjectDatabase db(o.db, ObjectDatabase::Mode::kCreate);
            db.PutObjects(built);
            for (const ObjectEntry* e : built)
              Info("mesh-and-flatten: " + e->record.name + ": " +
                   std::to_string(e->mesh.NumVertices()) + " vertices, " +
                   std::to_string(e->mesh.NumFaces()) + " faces, " +
                   std::to_string(e->features.size()) + " features");
            if (!o.stamp.empty())
              for (size_t i : built_index) WriteFileAtomic(fs::path(o.templates[i]) / o.stamp, "");
          } catch (const std::exception& e) {
            for (size_t i : built_index) errors[i] = e.what();
          }
        }
        progress.Done();
        return ReportBatch("mesh-and-flatten", errors, "template(s)");
      });
}

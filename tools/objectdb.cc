// objectdb: administration of the object database.
#include <cstdio>
#include <opencv2/core.hpp>

#include "common/tool_main.h"
#include "geometry/mesh_io.h"
#include "objectdb/object_database.h"
#include "util/error.h"
#include "util/json_io.h"
#include "util/progress.h"

using namespace defrecon;

namespace {

std::string SizeText(const ObjectRecord& r) {
  char buffer[64];
  if (r.width_mm && r.height_mm) {
    std::snprintf(buffer, sizeof(buffer), "%gx%g mm", *r.width_mm, *r.height_mm);
  } else if (r.extent_mm) {
    std::snprintf(buffer, sizeof(buffer), "extent %g mm", *r.extent_mm);
  } else {
    return "-";
  }
  return buffer;
}

Json RecordJson(const ObjectRecord& r, const ObjectFeatures& f, const TriMesh& m) {
  Json j = {{"name", r.name},         {"kind", ToString(r.kind)},
            {"material", r.material}, {"deformation", r.deformation},
            {"notes", r.notes},       {"created_at", r.created_at},
            {"features", f.size()},   {"vertices", m.NumVertices()},
            {"faces", m.NumFaces()}};
  if (r.stiffness) j["stiffness"] = *r.stiffness;
  if (r.width_mm) j["size_mm"] = {*r.width_mm, *r.height_mm};
  if (r.extent_mm) j["extent_mm"] = *r.extent_mm;
  Json sources = Json::array();
  for (const auto& s : r.sources) sources.push_back({{"path", s.path}, {"sha256", s.sha256}});
  j["sources"] = sources;
  return j;
}

// An empty or mistyped folder would remove everything: a folder without any object folder
// is refused, the database untouched.
int Prune(const std::string& db_path, const std::string& objects_dir, bool dry_run) {
  std::error_code ec;
  if (!fs::is_directory(objects_dir, ec))
    Fail(objects_dir, "", "not a folder (expected the folder of object folders)");
  int folders = 0;
  for (const auto& entry : fs::directory_iterator(objects_dir))
    folders += fs::exists(entry.path() / "object.json");
  ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadWrite);
  std::vector<std::string> gone;
  for (const ObjectRecord& r : db.ListObjects())
    if (!fs::exists(fs::path(objects_dir) / r.name / "object.json")) gone.push_back(r.name);
  if (folders == 0 && !gone.empty())
    Fail(objects_dir, "",
         "holds no object folder (<name>/object.json); refusing to remove all " +
             std::to_string(gone.size()) + " objects ('objectdb remove NAME' removes one)");
  for (const std::string& name : gone)
    Info("objectdb: " + std::string(dry_run ? "would remove " : "removing ") + name);
  if (!dry_run && !gone.empty()) {
    db.RemoveObjects(gone);
    Info("objectdb: removed " + std::to_string(gone.size()) +
         " object(s) (run 'index-vocab --add' to update the index)");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string db_path = "objects.db";
  std::string name, out_dir = ".";
  bool json = false;
  CLI::App* init = nullptr;
  CLI::App *list = nullptr, *show = nullptr, *remove = nullptr, *exporter = nullptr;
  CLI::App *check = nullptr, *upgrade = nullptr, *prune = nullptr;
  std::string objects_dir;
  bool dry_run = false;
  return RunTool(
      "objectdb", "Administration of a defrecon object database.", argc, argv,
      [&](CLI::App& app) {
        app.add_option("--db", db_path, "Object database file")->capture_default_str();
        app.require_subcommand(1);
        init = app.add_subcommand("init", "Create an empty database (no-op if it exists)");
        list = app.add_subcommand("list", "List the objects");
        list->add_flag("--json", json, "JSON on stdout");
        show = app.add_subcommand("show", "Show one object");
        show->add_option("name", name, "Object name")->required();
        show->add_flag("--json", json, "JSON on stdout");
        remove = app.add_subcommand("remove", "Remove an object and all its data");
        remove->add_option("name", name, "Object name")->required();
        exporter = app.add_subcommand(
            "export", "Write an object's template as PLY (x y z u v) and textured OBJ");
        exporter->add_option("name", name, "Object name")->required();
        exporter->add_option("-o,--out", out_dir, "Folder receiving <name>.ply/.obj/...")
            ->capture_default_str();
        prune = app.add_subcommand(
            "prune", "Remove the objects whose folder OBJECTS/<name>/object.json is gone");
        prune->add_option("objects", objects_dir, "The folder of object folders")->required();
        prune->add_flag("-n,--dry-run", dry_run, "Only list what would be removed");
        check = app.add_subcommand("check", "Check integrity and schema version");
        upgrade = app.add_subcommand("upgrade", "Migrate an older database to this version");
      },
      [&]() -> int {
        if (init->parsed()) {
          ObjectDatabase db(db_path, ObjectDatabase::Mode::kCreate);
          Info("objectdb: " + db_path + ": schema version " + std::to_string(db.SchemaVersion()));
          return 0;
        }
        if (upgrade->parsed()) {
          ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadWrite);
          Info("objectdb: " + db_path + ": schema version " + std::to_string(db.SchemaVersion()));
          return 0;
        }
        if (remove->parsed()) {
          ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadWrite);
          if (!db.RemoveObject(name))
            Fail(db_path, "object " + name, "no such object ('objectdb list' shows them)");
          Info("objectdb: removed " + name + " (run 'index-vocab --add' to update the index)");
          return 0;
        }
        if (prune->parsed()) return Prune(db_path, objects_dir, dry_run);
        const ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadOnly);
        if (list->parsed()) {
          const auto records = db.ListObjects();
          if (json) {
            Json all = Json::array();
            for (const auto& r : records)
              all.push_back(RecordJson(r, db.LoadFeatures(r.id), db.LoadMesh(r.id, nullptr)));
            std::printf("%s\n", all.dump(2).c_str());
            return 0;
          }
          std::printf("%-24s %-16s %-12s %-18s %9s %9s  %s\n", "NAME", "KIND", "MATERIAL", "SIZE",
                      "FEATURES", "VERTICES", "CREATED");
          for (const auto& r : records) {
            const auto f = db.LoadFeatures(r.id);
            const auto m = db.LoadMesh(r.id, nullptr);
            std::printf("%-24s %-16s %-12s %-18s %9zu %9zu  %s\n", r.name.c_str(),
                        ToString(r.kind).c_str(), r.material.c_str(), SizeText(r).c_str(), f.size(),
                        m.NumVertices(), r.created_at.c_str());
          }
          return 0;
        }
        if (show->parsed()) {
          const ObjectEntry e = db.LoadEntry(name);
          Json j = RecordJson(e.record, e.features, e.mesh);
          j["manifest"] = Json::parse(e.record.manifest, nullptr, false);
          if (e.texture)
            j["texture"] = {{"format", e.texture->format},
                            {"width", e.texture->width},
                            {"height", e.texture->height},
                            {"px_per_mm", e.texture->px_per_mm}};
          j["face_metric"] = e.face_metric.empty() ? "identity" : "per face";
          std::printf("%s\n", j.dump(2).c_str());
          return 0;
        }
        if (exporter->parsed()) {
          const ObjectEntry e = db.LoadEntry(name);
          const fs::path dir(out_dir);
          fs::create_directories(dir);
          WritePly(dir / (name + ".ply"), e.mesh);
          std::string texture_file;
          double uw = 1, vh = 1;
          if (e.record.width_mm) {
            uw = *e.record.width_mm;
            vh = *e.record.height_mm;
          }
          if (e.texture) {
            texture_file = name + "_texture." + e.texture->format;
            const std::string bytes(e.texture->data.begin(), e.texture->data.end());
            WriteFileAtomic(dir / texture_file, bytes);
            if (!e.record.width_mm) {
              uw = e.texture->width / e.texture->px_per_mm;
              vh = e.texture->height / e.texture->px_per_mm;
            }
          }
          WriteObj(dir / (name + ".obj"), e.mesh, uw, vh, texture_file);
          Info("objectdb: wrote " + (dir / (name + ".ply")).string() + " and " +
               (dir / (name + ".obj")).string());
          return 0;
        }
        if (check->parsed()) {
          const auto problems = db.Check();
          for (const auto& p : problems)
            std::fprintf(stderr, "objectdb: %s: %s\n", db_path.c_str(), p.c_str());
          const size_t n = db.ListObjects().size();
          if (problems.empty()) {
            std::printf("%s: ok, schema version %d, %zu object(s)\n", db_path.c_str(),
                        db.SchemaVersion(), n);
            return 0;
          }
          std::printf("%s: %zu problem(s)\n", db_path.c_str(), problems.size());
          return 1;
        }
        return 2;
      });
}

// objectdb: administration of the object database.
#include <cstdio>

#include "common/tool_main.h"
#include "geometry/mesh_io.h"
#include "model/object_export.h"
#include "objectdb/object_database.h"
#include "objects/manifest.h"
#include "util/error.h"
#include "util/json_io.h"
#include "util/progress.h"

using namespace defrecon;

int main(int argc, char** argv) {
  std::string db_path = "objects.db";
  std::string name, out_dir = ".";
  bool json = false;
  CLI::App *init = nullptr, *list = nullptr, *show = nullptr, *remove = nullptr;
  CLI::App *exporter = nullptr, *check = nullptr, *upgrade = nullptr, *prune = nullptr;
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
        if (init->parsed() || upgrade->parsed()) {
          ObjectDatabase db(db_path, init->parsed() ? ObjectDatabase::Mode::kCreate
                                                    : ObjectDatabase::Mode::kReadWrite);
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
        if (prune->parsed()) {
          const std::set<std::string> folders = ObjectFolderNames(objects_dir);
          ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadWrite);
          const std::vector<std::string> gone =
              ObjectsWithoutFolder(db.ListObjects(), folders, objects_dir);
          for (const std::string& n : gone)
            Info("objectdb: " + std::string(dry_run ? "would remove " : "removing ") + n);
          if (dry_run || gone.empty()) return 0;
          db.RemoveObjects(gone);
          Info("objectdb: removed " + std::to_string(gone.size()) +
               " object(s) (run 'index-vocab --add' to update the index)");
          return 0;
        }
        const ObjectDatabase db(db_path, ObjectDatabase::Mode::kReadOnly);
        if (list->parsed()) {
          const auto records = db.ListObjects();
          if (json) {
            Json all = Json::array();
            for (const auto& r : records)
              all.push_back(
                  ObjectJson(r, db.LoadFeatures(r.id).size(), db.LoadMesh(r.id, nullptr)));
            std::printf("%s\n", all.dump(2).c_str());
            return 0;
          }
          std::printf("%s\n", ObjectListHeader().c_str());
          for (const auto& r : records)
            std::printf("%s\n", ObjectListLine(r, db.LoadFeatures(r.id).size(),
                                               db.LoadMesh(r.id, nullptr).NumVertices())
                                    .c_str());
          return 0;
        }
        if (show->parsed()) {
          std::printf("%s\n", ObjectEntryJson(db.LoadEntry(name)).dump(2).c_str());
          return 0;
        }
        if (exporter->parsed()) {
          const ObjectEntry e = db.LoadEntry(name);
          const fs::path dir(out_dir);
          fs::create_directories(dir);
          WritePly(dir / (name + ".ply"), e.mesh);
          WriteTexturedObj(dir, name, e.mesh, e.record, e.texture);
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

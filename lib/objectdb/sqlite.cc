#include "objectdb/sqlite.h"

#include <sqlite3.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <filesystem>

#include "util/error.h"
#include "util/files.h"

namespace defrecon {

namespace {

// A database in a folder this process cannot write (a read-only mount, a shared copy) cannot
// be read in WAL mode, which needs the -shm file beside it; nobody can write it there
// either, so it is opened as immutable: plain reads of the file, no locks.
bool InUnwritableFolder(const std::string& path) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  return ::access(dir.empty() ? "." : dir.c_str(), W_OK) != 0;
}

// "file:" URI of a path, percent-encoding what a URI cannot hold.
std::string FileUri(const std::string& path) { return "file:" + PercentEncode(path, "/"); }

}  // namespace

SqliteConnection::SqliteConnection(const std::string& path, bool read_only) : path_(path) {
  int flags = read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
  std::string name = path;
  if (read_only && InUnwritableFolder(path)) {
    name = FileUri(path) + "?immutable=1";
    flags |= SQLITE_OPEN_URI;
  }
  if (sqlite3_open_v2(name.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    const std::string message = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    Fail(path, "", "cannot open database (" + message + ")");
  }
  // Several steps of a pipeline may wait on each other's writes.
  sqlite3_busy_timeout(db_, 30000);
}

SqliteConnection::~SqliteConnection() { sqlite3_close(db_); }

void SqliteConnection::Throw(const std::string& context) const {
  const int code = sqlite3_errcode(db_);
  std::string what = sqlite3_errmsg(db_);
  if (code == SQLITE_NOTADB) what = "not a SQLite database";
  Fail(path_, context, what);
}

void SqliteConnection::Exec(const std::string& sql) {
  if (!ExecUnlessBusy(sql)) Fail(path_, "", sqlite3_errmsg(db_));
}

bool SqliteConnection::ExecUnlessBusy(const std::string& sql) {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error) == SQLITE_OK) return true;
  const std::string message = error ? error : "unknown error";
  sqlite3_free(error);
  const int code = sqlite3_errcode(db_);
  if ((code & 0xff) == SQLITE_BUSY) return false;
  if (code == SQLITE_NOTADB) Fail(path_, "", "not a SQLite database");
  Fail(path_, "", message);
}

SqliteStatement::SqliteStatement(const SqliteConnection& db, const std::string& sql)
    : db_(db), sql_(sql) {
  if (sqlite3_prepare_v2(db.handle(), sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) db.Throw("");
}

SqliteStatement::~SqliteStatement() { sqlite3_finalize(stmt_); }

SqliteStatement& SqliteStatement::Bind(int index, int64_t value) {
  sqlite3_bind_int64(stmt_, index, value);
  return *this;
}
SqliteStatement& SqliteStatement::Bind(int index, double value) {
  sqlite3_bind_double(stmt_, index, value);
  return *this;
}
SqliteStatement& SqliteStatement::Bind(int index, const std::string& value) {
  sqlite3_bind_text(stmt_, index, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT);
  return *this;
}
SqliteStatement& SqliteStatement::BindBlob(int index, const void* data, size_t bytes) {
  // A zero-length blob must still be a blob, not NULL.
  static const char kEmpty = 0;
  sqlite3_bind_blob64(stmt_, index, bytes ? data : &kEmpty, bytes, SQLITE_TRANSIENT);
  return *this;
}
SqliteStatement& SqliteStatement::BindNull(int index) {
  sqlite3_bind_null(stmt_, index);
  return *this;
}

bool SqliteStatement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.Throw("");
}

void SqliteStatement::Run() {
  while (Step()) {
  }
}

void SqliteStatement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

int64_t SqliteStatement::Int(int column) const { return sqlite3_column_int64(stmt_, column); }
double SqliteStatement::Double(int column) const { return sqlite3_column_double(stmt_, column); }
std::string SqliteStatement::Text(int column) const {
  const auto* p = sqlite3_column_text(stmt_, column);
  return p ? std::string(reinterpret_cast<const char*>(p),
                         static_cast<size_t>(sqlite3_column_bytes(stmt_, column)))
           : std::string();
}
bool SqliteStatement::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}
std::vector<unsigned char> SqliteStatement::Blob(int column) const {
  const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(stmt_, column));
  const int n = sqlite3_column_bytes(stmt_, column);
  return p ? std::vector<unsigned char>(p, p + n) : std::vector<unsigned char>();
}

SqliteTransaction::SqliteTransaction(SqliteConnection& db) : db_(db) {
  // IMMEDIATE takes the write lock now, so concurrent writers queue on the busy timeout
  // instead of failing half-way.
  db_.Exec("BEGIN IMMEDIATE");
}

SqliteTransaction::~SqliteTransaction() {
  if (!done_) sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void SqliteTransaction::Commit() {
  db_.Exec("COMMIT");
  done_ = true;
}

}  // namespace defrecon

#pragma once

#include <cstdint>
#include <string>
#include <vector>

// SQLite's handles, declared only: <sqlite3.h> stays inside this module's sources.
struct sqlite3;
struct sqlite3_stmt;

namespace defrecon {

// Thin RAII over sqlite3: a connection and prepared statements. Errors become defrecon::Error
// with the database path and SQLite's message.
class SqliteConnection {
 public:
  SqliteConnection(const std::string& path, bool read_only);
  ~SqliteConnection();
  SqliteConnection(const SqliteConnection&) = delete;
  SqliteConnection& operator=(const SqliteConnection&) = delete;

  void Exec(const std::string& sql);
  // The same, but false (nothing done) when SQLite answers "busy" without waiting: changing
  // the journal mode does not use the busy timeout.
  bool ExecUnlessBusy(const std::string& sql);
  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void Throw(const std::string& context) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class SqliteStatement {
 public:
  SqliteStatement(const SqliteConnection& db, const std::string& sql);
  ~SqliteStatement();
  SqliteStatement(const SqliteStatement&) = delete;
  SqliteStatement& operator=(const SqliteStatement&) = delete;

  SqliteStatement& Bind(int index, int64_t value);
  SqliteStatement& Bind(int index, double value);
  SqliteStatement& Bind(int index, const std::string& value);
  SqliteStatement& BindBlob(int index, const void* data, size_t bytes);
  SqliteStatement& BindNull(int index);
  // True while a row is available.
  bool Step();
  void Run();  // Step once, expecting no row.
  void Reset();

  int64_t Int(int column) const;
  double Double(int column) const;
  std::string Text(int column) const;
  bool IsNull(int column) const;
  std::vector<unsigned char> Blob(int column) const;

 private:
  const SqliteConnection& db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

// Commits on Commit(), rolls back if destroyed before (exception paths).
class SqliteTransaction {
 public:
  explicit SqliteTransaction(SqliteConnection& db);
  ~SqliteTransaction();
  void Commit();

 private:
  SqliteConnection& db_;
  bool done_ = false;
};

}  // namespace defrecon

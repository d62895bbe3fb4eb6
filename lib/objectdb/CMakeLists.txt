# The schema's SQL is embedded from schemas/ so the file stays the single source of truth.
set(schema_sql ${PROJECT_SOURCE_DIR}/schemas/objectdb.sql)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${schema_sql})
file(READ ${schema_sql} OBJECTDB_SCHEMA_SQL)
configure_file(schema_sql.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/objectdb/schema_sql.h @ONLY)

defrecon_module(objectdb
  SOURCES sqlite.cc object_database.cc
  DEPS defrecon_features defrecon_geometry SQLite::SQLite3)
target_include_directories(defrecon_objectdb PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

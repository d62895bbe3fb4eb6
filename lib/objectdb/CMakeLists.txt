# The schema's SQL and its migrations are embedded from schemas/ so the files stay the single
# source of truth.
set(schema_sql ${PROJECT_SOURCE_DIR}/schemas/objectdb.sql)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${schema_sql})
file(READ ${schema_sql} OBJECTDB_SCHEMA_SQL)
file(GLOB migration_files CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/schemas/migrations/[0-9][0-9][0-9]_to_[0-9][0-9][0-9].sql)
set(OBJECTDB_MIGRATIONS "")
foreach(file IN LISTS migration_files)
  get_filename_component(name ${file} NAME)
  string(SUBSTRING ${name} 0 3 from)
  math(EXPR from "${from}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
  file(READ ${file} sql)
  string(APPEND OBJECTDB_MIGRATIONS "    {${from}, R\"sql(${sql})sql\"},\n")
endforeach()
configure_file(schema_sql.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/objectdb/schema_sql.h @ONLY)

defrecon_module(objectdb
  SOURCES sqlite.cc object_database.cc
  DEPS defrecon_model PRIVATE SQLite::SQLite3)
target_include_directories(defrecon_objectdb PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/util/version.h @ONLY)
defrecon_module(util
  SOURCES error.cc files.cc progress.cc sha256.cc json_io.cc statistics.cc mapped_file.cc
          option_check.cc
  DEPS nlohmann_json::nlohmann_json TBB::tbb PRIVATE OpenSSL::Crypto)
target_include_directories(defrecon_util PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)

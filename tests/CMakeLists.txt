# Tool-level tests: each tests/<topic>_test.cc runs the real executables on real files.
file(GLOB tool_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(source ${tool_tests})
  get_filename_component(name ${source} NAME_WE)
  # A file with a "<Suite>SharedSetup" case shares that setup among its cases.
  file(STRINGS ${source} shared REGEX "SharedSetup, Prepare")
  set(shared_setup)
  if(shared)
    set(shared_setup SHARED_SETUP)
  endif()
  defrecon_test(${name} ${shared_setup} SOURCES ${source}
                DEPS defrecon_reconstruction defrecon_objects)
  # The tools must exist before these run.
  add_dependencies(${name} all_tools)
endforeach()

# kill -9 at 20 random moments of each pipeline, then a re-run (tests/kill_resume.sh); the
# seed is fixed so a failure replays. Label orchestration: what they test is the processes'
# handling (make, SQLite transactions, renames), so the sanitized pass (make test-sanitize)
# leaves them out; the code they run is sanitized through the other tests.
foreach(what ingest batch)
  add_test(NAME KillResume.${what}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_resume.sh ${CMAKE_BINARY_DIR}/bin ${what} 20 1)
  set_tests_properties(KillResume.${what} PROPERTIES PROCESSORS 2 TIMEOUT 600
                       LABELS orchestration)
endforeach()

# The Debian package built (CPack), checked by lintian, installed on this machine, the sample
# ingest and batch run from the installed files alone and compared with the build tree's, then
# removed (tests/package_test.sh): as root with dpkg, skipped otherwise. It installs into /usr,
# so alone (and under a machine-wide lock against other build folders). Not for sanitized or
# fuzzing builds, whose tools are no product.
if(NOT DEFRECON_SANITIZE AND NOT DEFRECON_FUZZ)
  add_test(NAME Package.InstallRunRemove
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${CMAKE_BINARY_DIR}
                   ${CMAKE_CPACK_COMMAND})
  set_tests_properties(Package.InstallRunRemove PROPERTIES LABELS package SKIP_RETURN_CODE 77
                       RUN_SERIAL TRUE TIMEOUT 400)
endif()

# ingest.mk and reconstruct.mk with CLUSTER=slurm on a single-node SLURM cluster of this machine
# (tests/slurm/start-cluster, which installs slurm-wlm and munge when missing): the same objects
# and results as locally, a failed or cancelled chunk named with its job id and log, only it
# redone on re-submission (tests/slurm_test.sh). As root, skipped otherwise or when SLURM
# cannot start; it runs daemons on two ports of localhost, so alone. Orchestration, like
# KillResume.
add_test(NAME Slurm.ReconstructArray
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(Slurm.ReconstructArray PROPERTIES LABELS "slurm;orchestration" SKIP_RETURN_CODE 77
                     RUN_SERIAL TRUE TIMEOUT 600)

# Focal length self-calibration on 8 synth-scene photos taken at 0.6-2x the image width and
# reconstructed without calibration (bench/focal_set.sh): the median estimate within 1.5% and
# 80% of the photos within 3% (at 8cf809f: median 0.36%, 6 of 6, worst 0.75%).
add_test(NAME FocalSelfCalibration.SyntheticPhotos
         COMMAND ${CMAKE_COMMAND} -E env MAX_MEDIAN_ERROR=1.5 MIN_SHARE_WITHIN_3=0.8
                 ${PROJECT_SOURCE_DIR}/bench/focal_set.sh ${CMAKE_BINARY_DIR}/tests/focal_set
                 ${CMAKE_BINARY_DIR}/bin 8101 8)
set_tests_properties(FocalSelfCalibration.SyntheticPhotos PROPERTIES PROCESSORS 2 TIMEOUT 600)

# A near-affine view: focal set 8002's fourth photo, a near-flat sheet (bent 1 degree) at 1.87x the
# image width, whose best sample is 7.9% long, must come within 3% with its three neighbours. The
# walk down the focal length's profile brings it to 2.3%, and so does the refinement with the
# focal length free in depth-scaled coordinates alone (RECONSTRUCT_FLAGS=--focal-profile-steps=0);
# at ab4e66d, before those coordinates, that stayed at +7.96% and failed.
add_test(NAME FocalSelfCalibration.NearAffineView
         COMMAND ${CMAKE_COMMAND} -E env MIN_SHARE_WITHIN_3=1
                 ${PROJECT_SOURCE_DIR}/bench/focal_set.sh ${CMAKE_BINARY_DIR}/tests/focal_affine
                 ${CMAKE_BINARY_DIR}/bin 8002 4)
set_tests_properties(FocalSelfCalibration.NearAffineView PROPERTIES PROCESSORS 2 TIMEOUT 600)

# Module order, <sqlite3.h> only in objectdb, thin tools (tests/architecture_check.py).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Architecture.ModuleOrderSqliteAndThinTools
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/architecture_check.py
                 ${PROJECT_SOURCE_DIR})

find_package(CGAL REQUIRED)
defrecon_module(meshing
  SOURCES surface_meshing.cc flattening.cc surface_entry.cc rigid_alignment.cc
  DEPS defrecon_objects defrecon_model defrecon_geometry CGAL::CGAL Eigen3::Eigen)
# LSCM and hole fairing use CGAL's Eigen solvers.
target_compile_definitions(defrecon_meshing PRIVATE CGAL_EIGEN3_ENABLED)

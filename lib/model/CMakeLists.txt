defrecon_module(model
  SOURCES object_model.cc object_export.cc
  DEPS defrecon_features defrecon_geometry)

defrecon_module(model
  SOURCES object_model.cc
  DEPS defrecon_features defrecon_geometry)

defrecon_module(objects
  SOURCES manifest.cc sheet_template.cc template_files.cc
  DEPS defrecon_model defrecon_features defrecon_geometry opencv_calib3d)

# The confidence model fitted by make calibrate-confidence, embedded so the tools need no file.
set(confidence_model ${CMAKE_CURRENT_SOURCE_DIR}/confidence_model.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${confidence_model})
file(READ ${confidence_model} CONFIDENCE_MODEL_JSON)
configure_file(confidence_model_json.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/reconstruction/confidence_model_json.h @ONLY)

defrecon_module(reconstruction
  SOURCES object_reconstruction.cc photo_reconstruction.cc overlay.cc batch_summary.cc
          confidence.cc
  DEPS defrecon_sft defrecon_warp defrecon_results defrecon_objectdb opencv_calib3d opencv_imgproc
  TEST_DEPS defrecon_objects)
target_include_directories(defrecon_reconstruction PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

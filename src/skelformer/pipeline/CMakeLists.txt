# sf_pipeline: the whole capture (`skelformer capture`): detect -> triangulate -> filter -> solve -> gap filling ->
# export, with the scene's up direction and floor and the run's summary. It sits above the stage modules and
# below the CLI.
# The overlay (capture_overlay.h) reads the videos with OpenCV and draws with sf_render.
sf_module_sources(SF_PIPELINE_SOURCES)
set(SF_PIPELINE_PRIVATE_DEPS nlohmann_json::nlohmann_json)
if(OpenCV_FOUND)
  list(APPEND SF_PIPELINE_PRIVATE_DEPS ${OpenCV_LIBS})
endif()
sf_add_library(NAME pipeline SOURCES ${SF_PIPELINE_SOURCES}
  DEPS sf_detect sf_ik sf_io sf_render sf_synth sf_triangulation sf_body sf_geometry sf_keypoints sf_camera sf_core_torch
  Eigen3::Eigen PRIVATE_DEPS ${SF_PIPELINE_PRIVATE_DEPS} TORCH)
if(OpenCV_FOUND)
  target_compile_definitions(sf_pipeline PRIVATE SF_PIPELINE_WITH_OPENCV=1)
endif()
sf_add_module_tests(MODULE pipeline TIMEOUT 600 DEPS sf_pipeline)

# sf_pipeline: the whole capture (`skelformer capture`): detect -> triangulate -> filter -> solve -> gap filling ->
# export, with the scene's up direction and floor and the run's summary. It sits above the stage modules and
# below the CLI.
sf_module_sources(SF_PIPELINE_SOURCES)
sf_add_library(NAME pipeline SOURCES ${SF_PIPELINE_SOURCES}
  DEPS sf_detect sf_ik sf_io sf_triangulation sf_body sf_geometry sf_keypoints sf_camera sf_core_torch Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json TORCH)
sf_add_module_tests(MODULE pipeline TIMEOUT 600 DEPS sf_pipeline)

# sf_synth: the synthetic studio (a person-like body rendered through a ring of calibrated cameras, built-in
# motions, ground truth) and the regressor learned from a 2D detector's answers on its images.
sf_module_sources(SF_SYNTH_SOURCES)
sf_add_library(NAME synth SOURCES ${SF_SYNTH_SOURCES}
  DEPS sf_render sf_camera sf_body sf_io sf_geometry sf_keypoints sf_core_torch Eigen3::Eigen PRIVATE_DEPS TORCH)
sf_add_module_tests(MODULE synth TIMEOUT 300 DEPS sf_synth)

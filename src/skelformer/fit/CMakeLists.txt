# sf_fit: the fits after the network (`skelformer solve`): the compact body forward for many poses of one shape
# (body_subset.h), the closed-form root and sequence-shape fits (sequence_fit.h) and the batched
# Levenberg-Marquardt pose refinement (pose_refine.h). The training loss uses the same body forward.
sf_module_sources(SF_FIT_SOURCES)
sf_add_library(NAME fit SOURCES ${SF_FIT_SOURCES}
  DEPS sf_runtime sf_core_torch sf_geometry sf_keypoints sf_body PRIVATE_DEPS TORCH)
sf_add_module_tests(MODULE fit TIMEOUT 300 DEPS sf_fit)

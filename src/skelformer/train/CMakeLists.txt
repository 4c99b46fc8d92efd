# sf_train: training the skeletal transformer (`skelformer train`, `data`, `bench ik`): pose data (AMASS npz,
# BVH retargeting, the refit to SMPL's convention, quality checks), pose statistics and synthetic poses,
# training batches, the trainer, evaluation under the paper's protocol and the robustness benchmark (bench accuracy).
sf_module_sources(SF_TRAIN_SOURCES)
sf_add_library(NAME train SOURCES ${SF_TRAIN_SOURCES}
  DEPS sf_ik sf_fit sf_core_torch sf_geometry sf_keypoints sf_body sf_io sf_render
  PRIVATE_DEPS nlohmann_json::nlohmann_json TORCH)
sf_add_module_tests(MODULE train TIMEOUT 300 DEPS sf_train)

#include "skelformer/ik/mirroring.h"

#include <torch/torch.h>

namespace skelformer {

const std::vector<int64_t>& smplh_flip_permutation() {
  static const std::vector<int64_t> perm = [] {
    std::vector<int64_t> p(kSmplhJoints);
    const int64_t body[22] = {0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20};
    for (int j = 0; j < 22; ++j) p[j] = body[j];
    for (int j = 0; j < 15; ++j) p[22 + j] = 37 + j, p[37 + j] = 22 + j;
    return p;
  }();
  return perm;
}

at::Tensor mirror_rotations(const at::Tensor& R, const std::vector<int64_t>& perm) {
  auto idx = torch::tensor(perm, torch::TensorOptions().dtype(torch::kLong).device(R.device()));
  auto s = torch::tensor({-1.0, 1.0, 1.0}, R.options());
  auto Rp = R.index_select(-3, idx);
  // S R S: entry (i, k) times s_i s_k.
  return Rp * (s.view({3, 1}) * s.view({1, 3}));
}

at::Tensor mirror_points(const at::Tensor& p, const std::vector<int64_t>& perm) {
  auto idx = torch::tensor(perm, torch::TensorOptions().dtype(torch::kLong).device(p.device()));
  return p.index_select(-2, idx) * torch::tensor({-1.0, 1.0, 1.0}, p.options());
}

at::Tensor permute_points(const at::Tensor& v, const std::vector<int64_t>& perm) {
  auto idx = torch::tensor(perm, torch::TensorOptions().dtype(torch::kLong).device(v.device()));
  return v.index_select(-1, idx);
}

}  // namespace skelformer

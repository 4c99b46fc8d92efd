// Attribute access and layout conversion for the TF.js graph runner (tfjs_ops.h).
#include <torch/torch.h>

#include "skelformer/core/check.h"
#include "skelformer/detect/tfjs_ops.h"

namespace skelformer::tfjs {

at::Tensor logical(const Value& v) {
  return v.nchw ? v.t.permute({0, 2, 3, 1}) : v.t;
}

at::Tensor as_nchw(const Value& v, const std::string& what) {
  if (v.nchw) return v.t;
  SF_THROW_IF(v.t.dim() != 4, "{}: expected a 4-D NHWC tensor, got rank {}", what, v.t.dim());
  return v.t.permute({0, 3, 1, 2}).contiguous();
}

std::string base64_decode(const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+' || c == '-') return 62;
    if (c == '/' || c == '_') return 63;
    return -1;
  };
  std::string out;
  uint32_t buf = 0;  // only the low 14 bits are ever pending: keep it masked so the shift cannot overflow
  int bits = 0;
  for (char c : s) {
    if (c == '=') break;
    int v = val(c);
    SF_THROW_IF(v < 0, "invalid base64 character '{}' in attribute string '{}'", c, s);
    buf = ((buf << 6) | uint32_t(v)) & 0xffffffu;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((buf >> bits) & 0xff));
    }
  }
  return out;
}

namespace {

const nlohmann::json* find_attr(const NodeDef& n, const std::string& key) {
  if (!n.attr.is_object()) return nullptr;
  auto it = n.attr.find(key);
  return it == n.attr.end() ? nullptr : &*it;
}

// model.json writes int64 attributes as strings ("2") and sometimes as numbers.
int64_t json_int(const nlohmann::json& j, const NodeDef& n, const std::string& key) {
  if (j.is_string()) {
    try {
      return std::stoll(j.get<std::string>());
    } catch (const std::exception&) {
    }
  } else if (j.is_number()) {
    return j.get<int64_t>();
  }
  SF_THROW("node '{}' ({}): attribute '{}' holds {}, expected an integer", n.name, n.op, key, j.dump());
}

}  // namespace

std::string attr_string(const NodeDef& n, const std::string& key, const std::string& fallback) {
  const auto* a = find_attr(n, key);
  if (!a) return fallback;
  if (a->contains("s")) return base64_decode((*a)["s"].get<std::string>());
  if (a->contains("type")) return (*a)["type"].get<std::string>();
  SF_THROW("node '{}' ({}): attribute '{}' is {}, expected a string", n.name, n.op, key, a->dump());
}

int64_t attr_int(const NodeDef& n, const std::string& key, int64_t fallback) {
  const auto* a = find_attr(n, key);
  if (!a) return fallback;
  SF_THROW_IF(!a->contains("i"), "node '{}' ({}): attribute '{}' is {}, expected an integer", n.name, n.op, key,
              a->dump());
  return json_int((*a)["i"], n, key);
}

double attr_float(const NodeDef& n, const std::string& key, double fallback) {
  const auto* a = find_attr(n, key);
  if (!a) return fallback;
  SF_THROW_IF(!a->contains("f"), "node '{}' ({}): attribute '{}' is {}, expected a float", n.name, n.op, key,
              a->dump());
  const auto& f = (*a)["f"];
  if (f.is_string()) return std::stod(f.get<std::string>());
  return f.get<double>();
}

bool attr_bool(const NodeDef& n, const std::string& key, bool fallback) {
  const auto* a = find_attr(n, key);
  if (!a) return fallback;
  SF_THROW_IF(!a->contains("b"), "node '{}' ({}): attribute '{}' is {}, expected a bool", n.name, n.op, key,
              a->dump());
  return (*a)["b"].get<bool>();
}

std::vector<int64_t> attr_ints(const NodeDef& n, const std::string& key) {
  std::vector<int64_t> out;
  const auto* a = find_attr(n, key);
  if (!a) return out;
  SF_THROW_IF(!a->contains("list"), "node '{}' ({}): attribute '{}' is {}, expected a list", n.name, n.op, key,
              a->dump());
  const auto& l = (*a)["list"];
  if (l.contains("i"))
    for (const auto& v : l["i"]) out.push_back(json_int(v, n, key));
  return out;
}

std::vector<std::string> attr_strings(const NodeDef& n, const std::string& key) {
  std::vector<std::string> out;
  const auto* a = find_attr(n, key);
  if (!a) return out;
  SF_THROW_IF(!a->contains("list"), "node '{}' ({}): attribute '{}' is {}, expected a list", n.name, n.op, key,
              a->dump());
  const auto& l = (*a)["list"];
  if (l.contains("s"))
    for (const auto& v : l["s"]) out.push_back(base64_decode(v.get<std::string>()));
  return out;
}

}  // namespace skelformer::tfjs

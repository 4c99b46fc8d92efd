// TF.js graph model: model.json parsing, weight shards and dequantisation, the plan (topological order,
// constant folding) and its execution. Operators live in tfjs_ops*.cpp.
#include "skelformer/detect/tfjs_model.h"

#include <torch/torch.h>

#include <cstring>
#include <filesystem>
#include <set>

#include "skelformer/core/check.h"
#include "skelformer/core/file_io.h"
#include "skelformer/detect/tfjs_ops.h"

namespace skelformer {

using tfjs::Kernel;
using tfjs::NodeDef;
using tfjs::Value;

struct TfjsPlan {
  struct Step {
    Kernel kernel;
    std::vector<int> in;
    int out = -1;
  };
  std::string what;
  std::vector<std::string> inputs, outputs, output_keys;
  std::vector<int> input_slots, output_slots;
  std::vector<std::vector<int64_t>> input_shapes;  // -1 = any
  std::vector<Value> consts;                        // by slot; undefined tensor when not constant
  std::vector<Step> steps;
  std::vector<int> producer;                        // slot -> step index, -1 for constants and inputs
  std::set<std::string> ops;
};

namespace {

size_t element_bytes(const std::string& dtype, const std::string& what) {
  if (dtype == "float32" || dtype == "int32") return 4;
  if (dtype == "float16" || dtype == "uint16") return 2;
  if (dtype == "uint8" || dtype == "bool") return 1;
  SF_THROW("{}: unsupported weight dtype '{}' (supported: float32, int32, bool; quantised uint8, uint16, float16)",
           what, dtype);
}

// One weight from `bytes` (the concatenated shards of its group) at `offset`.
Value decode_weight(const nlohmann::json& w, const std::string& bytes, size_t& offset, const std::string& what) {
  std::string name = w.at("name").get<std::string>();
  std::string dtype = w.value("dtype", "float32");
  std::vector<int64_t> shape = w.at("shape").get<std::vector<int64_t>>();
  int64_t numel = 1;
  for (int64_t s : shape) numel *= s;
  std::string stored = dtype;
  double scale = 1, minv = 0;
  bool quant = w.contains("quantization");
  if (quant) {
    const auto& q = w["quantization"];
    stored = q.at("dtype").get<std::string>();
    scale = q.value("scale", 1.0);
    minv = q.value("min", 0.0);
    SF_THROW_IF(stored != "uint8" && stored != "uint16" && stored != "float16",
                "{}: weight '{}' has unsupported quantization dtype '{}' (supported: uint8, uint16, float16)", what,
                name, stored);
  }
  size_t nbytes = static_cast<size_t>(numel) * element_bytes(stored, what + ": weight '" + name + "'");
  SF_THROW_IF(offset + nbytes > bytes.size(),
              "{}: weight '{}' needs {} bytes at offset {} but the weight shards hold {} bytes", what, name, nbytes,
              offset, bytes.size());
  const void* p = bytes.data() + offset;
  offset += nbytes;
  auto raw = [&](at::ScalarType t) { return at::from_blob(const_cast<void*>(p), {numel}, t).clone(); };
  at::Tensor t;
  if (stored == "float32") t = raw(at::kFloat);
  else if (stored == "int32") t = raw(at::kInt).to(at::kLong);
  else if (stored == "bool") t = raw(at::kBool);
  else if (stored == "float16") t = raw(at::kHalf).to(at::kFloat);
  else if (stored == "uint8") t = raw(at::kByte).to(at::kFloat) * scale + minv;
  else t = raw(at::kShort).to(at::kInt).bitwise_and(0xffff).to(at::kFloat) * scale + minv;  // uint16
  if (quant && dtype == "int32") t = at::round(t).to(at::kLong);
  else if (quant && dtype == "bool") t = t.ne(0);
  else SF_THROW_IF(quant && dtype != "float32", "{}: weight '{}': quantised dtype '{}' unsupported", what, name, dtype);
  return Value{t.reshape(shape), false};
}

// Constant with its value inline in the node (attr.value.tensor), as some converters write small scalars.
bool inline_const(const NodeDef& n, Value& out) {
  if (!n.attr.contains("value") || !n.attr["value"].contains("tensor")) return false;
  const auto& t = n.attr["value"]["tensor"];
  std::vector<int64_t> shape;
  if (t.contains("tensorShape") && t["tensorShape"].contains("dim"))
    for (const auto& d : t["tensorShape"]["dim"]) shape.push_back(std::stoll(d.value("size", "1")));
  if (t.contains("floatVal")) {
    auto v = t["floatVal"].get<std::vector<float>>();
    out.t = at::tensor(v, at::kFloat);
  } else if (t.contains("intVal")) {
    std::vector<int64_t> v;
    for (const auto& x : t["intVal"]) v.push_back(x.is_string() ? std::stoll(x.get<std::string>()) : x.get<int64_t>());
    out.t = at::tensor(v, at::kLong);
  } else {
    return false;
  }
  int64_t numel = 1;
  for (int64_t s : shape) numel *= s;
  if (out.t.numel() == 1 && numel > 1) out.t = out.t.expand({numel}).clone();
  out.t = out.t.reshape(shape);
  return true;
}

std::string node_of(const std::string& ref, const std::string& what) {
  std::string r = ref;
  auto colon = r.rfind(':');
  if (colon != std::string::npos) {
    std::string idx = r.substr(colon + 1);
    SF_THROW_IF(idx != "0", "{}: input '{}' names output {} of a node; only single-output operators are supported",
                what, ref, idx);
    r = r.substr(0, colon);
  }
  return r;
}

std::unique_ptr<TfjsPlan> build_plan(const nlohmann::json& model, const std::map<std::string, Value>& weights,
                                     const std::string& what) {
  auto plan = std::make_unique<TfjsPlan>();
  plan->what = what;
  SF_THROW_IF(!model.contains("modelTopology") || !model["modelTopology"].contains("node"),
              "{}: missing modelTopology.node (expected a TF.js graph model)", what);
  std::vector<NodeDef> nodes;
  std::map<std::string, int> index;
  for (const auto& j : model["modelTopology"]["node"]) {
    NodeDef n;
    n.name = j.at("name").get<std::string>();
    n.op = j.at("op").get<std::string>();
    if (j.contains("input"))
      for (const auto& i : j["input"]) {
        std::string s = i.get<std::string>();
        if (!s.empty() && s[0] != '^') n.inputs.push_back(s);
      }
    if (j.contains("attr")) n.attr = j["attr"];
    SF_THROW_IF(index.count(n.name), "{}: node name '{}' repeats", what, n.name);
    index[n.name] = static_cast<int>(nodes.size());
    nodes.push_back(std::move(n));
    plan->ops.insert(nodes.back().op);
  }
  auto lookup = [&](const std::string& ref, const std::string& ctx) {
    std::string name = node_of(ref, ctx);
    auto it = index.find(name);
    SF_THROW_IF(it == index.end(), "{}: unknown node '{}'", ctx, name);
    return it->second;
  };

  // Outputs: the signature's, else every node nothing consumes.
  std::vector<std::pair<std::string, std::string>> outs;  // key, node
  if (model.contains("signature") && model["signature"].contains("outputs")) {
    for (const auto& [key, o] : model["signature"]["outputs"].items())
      outs.emplace_back(key, node_of(o.value("name", key), what + ": signature"));
    std::sort(outs.begin(), outs.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  } else {
    std::set<std::string> used;
    for (const auto& n : nodes)
      for (const auto& i : n.inputs) used.insert(node_of(i, what));
    for (const auto& n : nodes)
      if (!used.count(n.name) && n.op != "Const") outs.emplace_back(n.name, n.name);
  }
  SF_THROW_IF(outs.empty(), "{}: the graph has no outputs", what);

  // Topological order (iterative DFS) of the nodes the outputs need.
  std::vector<int> order, state(nodes.size(), 0);
  for (const auto& [key, name] : outs) {
    std::vector<std::pair<int, size_t>> stack{{lookup(name, what + ": output"), 0}};
    while (!stack.empty()) {
      auto& [id, next] = stack.back();
      if (state[id] == 2) { stack.pop_back(); continue; }
      state[id] = 1;
      const NodeDef& n = nodes[id];
      if (next < n.inputs.size()) {
        int c = lookup(n.inputs[next++], fmt::format("{}: node '{}'", what, n.name));
        SF_THROW_IF(state[c] == 1, "{}: the graph has a cycle through node '{}'", what, nodes[c].name);
        if (state[c] == 0) stack.emplace_back(c, 0);
      } else {
        state[id] = 2;
        order.push_back(id);
        stack.pop_back();
      }
    }
  }

  plan->consts.resize(nodes.size());
  plan->producer.assign(nodes.size(), -1);
  std::vector<char> is_const(nodes.size(), 0);
  for (int id : order) {
    const NodeDef& n = nodes[id];
    std::string ctx = fmt::format("{}: node '{}' ({})", what, n.name, n.op);
    if (n.op == "Const") {
      auto it = weights.find(n.name);
      Value v;
      if (it != weights.end()) v = it->second;
      else SF_THROW_IF(!inline_const(n, v), "{}: no weight in weightsManifest and no inline value", ctx);
      plan->consts[id] = v;
      is_const[id] = 1;
      continue;
    }
    if (n.op == "Placeholder") {
      plan->inputs.push_back(n.name);
      plan->input_slots.push_back(id);
      std::vector<int64_t> shape;
      if (n.attr.contains("shape") && n.attr["shape"].contains("shape") && n.attr["shape"]["shape"].contains("dim"))
        for (const auto& d : n.attr["shape"]["shape"]["dim"]) shape.push_back(std::stoll(d.value("size", "-1")));
      plan->input_shapes.push_back(shape);
      continue;
    }
    std::vector<int> in;
    std::vector<const Value*> consts;
    bool all_const = true;
    for (const auto& r : n.inputs) {
      int c = lookup(r, ctx);
      in.push_back(c);
      consts.push_back(is_const[c] ? &plan->consts[c] : nullptr);
      all_const = all_const && is_const[c];
    }
    Kernel k;
    try {
      k = tfjs::compile_node(n, consts);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", what, e.what()));
    }
    if (all_const && !n.inputs.empty()) {  // constant folding
      torch::NoGradGuard ng;
      plan->consts[id] = k(consts);
      is_const[id] = 1;
      continue;
    }
    plan->producer[id] = static_cast<int>(plan->steps.size());
    plan->steps.push_back({std::move(k), std::move(in), id});
  }
  for (const auto& [key, name] : outs) {
    plan->outputs.push_back(name);
    plan->output_keys.push_back(key);
    plan->output_slots.push_back(index.at(name));
  }
  return plan;
}

}  // namespace

TfjsGraphModel::TfjsGraphModel() = default;
TfjsGraphModel::~TfjsGraphModel() = default;
TfjsGraphModel::TfjsGraphModel(TfjsGraphModel&&) noexcept = default;
TfjsGraphModel& TfjsGraphModel::operator=(TfjsGraphModel&&) noexcept = default;

namespace {

nlohmann::json parse_json(const std::string& text, const std::string& what) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    SF_THROW("{}: not valid JSON ({})", what, e.what());
  }
}

std::map<std::string, Value> decode_group(const nlohmann::json& group, const std::string& bytes,
                                          const std::string& what) {
  std::map<std::string, Value> out;
  size_t offset = 0;
  for (const auto& w : group.at("weights")) {
    Value v = decode_weight(w, bytes, offset, what);
    out[w.at("name").get<std::string>()] = v;
  }
  return out;
}

// build_plan with the JSON library's exceptions (a node without "name" or "op", a field of the wrong type)
// turned into Error naming the file.
std::unique_ptr<TfjsPlan> build_plan_checked(const nlohmann::json& model, const std::map<std::string, Value>& weights,
                                             const std::string& what) {
  try {
    return build_plan(model, weights, what);
  } catch (const nlohmann::json::exception& e) {
    SF_THROW("{}: bad modelTopology ({})", what, e.what());
  } catch (const std::invalid_argument& e) {  // std::stoll of a shape or integer field that is not a number
    SF_THROW("{}: bad modelTopology (a number field holds no number: {})", what, e.what());
  } catch (const std::out_of_range& e) {
    SF_THROW("{}: bad modelTopology (a number field is out of range: {})", what, e.what());
  }
}

}  // namespace

TfjsGraphModel TfjsGraphModel::from_json(const std::string& text, const std::string& weight_bytes,
                                         const std::string& what) {
  nlohmann::json model = parse_json(text, what);
  std::map<std::string, Value> weights;
  size_t offset = 0;
  try {
    if (model.contains("weightsManifest"))
      for (const auto& g : model["weightsManifest"])
        for (const auto& w : g.at("weights")) weights[w.at("name").get<std::string>()] =
            decode_weight(w, weight_bytes, offset, what);
  } catch (const nlohmann::json::exception& e) {
    SF_THROW("{}: bad weightsManifest ({})", what, e.what());
  }
  TfjsGraphModel m;
  m.plan_ = build_plan_checked(model, weights, what);
  return m;
}

TfjsGraphModel TfjsGraphModel::load(const std::string& path) {
  nlohmann::json model = parse_json(read_file(path), path);
  std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::map<std::string, Value> weights;
  try {
    SF_THROW_IF(!model.contains("weightsManifest"), "{}: missing weightsManifest", path);
    for (const auto& g : model["weightsManifest"]) {
      std::string bytes;
      for (const auto& p : g.at("paths")) bytes += read_file((dir / p.get<std::string>()).string());
      for (auto& [k, v] : decode_group(g, bytes, path)) weights[k] = v;
    }
  } catch (const nlohmann::json::exception& e) {
    SF_THROW("{}: bad weightsManifest ({})", path, e.what());
  }
  TfjsGraphModel m;
  m.plan_ = build_plan_checked(model, weights, path);
  return m;
}

const std::vector<std::string>& TfjsGraphModel::input_names() const { return plan_->inputs; }
const std::vector<std::string>& TfjsGraphModel::output_names() const { return plan_->outputs; }
const std::vector<std::string>& TfjsGraphModel::output_keys() const { return plan_->output_keys; }
std::vector<std::string> TfjsGraphModel::op_types() const { return {plan_->ops.begin(), plan_->ops.end()}; }
int TfjsGraphModel::num_steps() const { return static_cast<int>(plan_->steps.size()); }

void TfjsGraphModel::to(const at::Device& device) {
  for (auto& v : plan_->consts)
    if (v.t.defined()) v.t = v.t.to(device);
}

std::vector<at::Tensor> TfjsGraphModel::run(const at::Tensor& input, const std::vector<std::string>& outputs) const {
  SF_THROW_IF(plan_->inputs.size() != 1, "{}: the model has {} inputs; name them", plan_->what, plan_->inputs.size());
  return run({{plan_->inputs[0], input}}, outputs);
}

std::vector<at::Tensor> TfjsGraphModel::run(const std::map<std::string, at::Tensor>& inputs,
                                            const std::vector<std::string>& outputs) const {
  SF_CHECK(plan_);
  const TfjsPlan& p = *plan_;
  c10::InferenceMode guard;
  std::vector<Value> slots = p.consts;
  at::Device device = at::kCPU;
  for (const auto& v : p.consts)
    if (v.t.defined()) { device = v.t.device(); break; }
  for (size_t i = 0; i < p.inputs.size(); ++i) {
    auto it = inputs.find(p.inputs[i]);
    SF_THROW_IF(it == inputs.end(), "{}: input '{}' not given", p.what, p.inputs[i]);
    at::Tensor t = it->second;
    const auto& shape = p.input_shapes[i];
    bool ok = shape.empty() || static_cast<size_t>(t.dim()) == shape.size();
    for (size_t d = 0; ok && d < shape.size(); ++d) ok = shape[d] < 0 || shape[d] == t.size(d);
    SF_THROW_IF(!ok, "{}: input '{}' has shape [{}], expected [{}] (NHWC, -1 = any)", p.what, p.inputs[i],
                fmt::join(t.sizes(), ", "), fmt::join(shape, ", "));
    t = t.to(device, at::kFloat);
    slots[p.input_slots[i]] = t.dim() == 4 ? Value{t.permute({0, 3, 1, 2}).contiguous(), true} : Value{t, false};
  }
  for (const auto& [name, t] : inputs)
    SF_THROW_IF(std::find(p.inputs.begin(), p.inputs.end(), name) == p.inputs.end(),
                "{}: unknown input '{}' (inputs: {})", p.what, name, fmt::join(p.inputs, ", "));

  std::vector<int> want;
  if (outputs.empty()) {
    want = p.output_slots;
  } else {
    for (const auto& o : outputs) {
      size_t idx = 0;
      while (idx < p.outputs.size() && p.outputs[idx] != o && p.output_keys[idx] != o) ++idx;
      SF_THROW_IF(idx == p.outputs.size(), "{}: '{}' is not an output (outputs: {}; keys: {})", p.what, o,
                  fmt::join(p.outputs, ", "), fmt::join(p.output_keys, ", "));
      want.push_back(p.output_slots[idx]);
    }
  }
  // Steps the wanted outputs need, and each slot's last use among them (freed after it).
  std::vector<char> needed(p.steps.size(), 0);
  std::vector<int> todo;
  for (int s : want)
    if (p.producer[s] >= 0) todo.push_back(p.producer[s]);
  while (!todo.empty()) {
    int st = todo.back();
    todo.pop_back();
    if (needed[st]) continue;
    needed[st] = 1;
    for (int s : p.steps[st].in)
      if (p.producer[s] >= 0 && !needed[p.producer[s]]) todo.push_back(p.producer[s]);
  }
  std::vector<int> last_use(slots.size(), -1);
  for (size_t st = 0; st < p.steps.size(); ++st)
    if (needed[st])
      for (int s : p.steps[st].in) last_use[s] = static_cast<int>(st);
  for (int s : want) last_use[s] = static_cast<int>(p.steps.size());

  std::vector<const Value*> args;
  for (size_t st = 0; st < p.steps.size(); ++st) {
    if (!needed[st]) continue;
    const auto& step = p.steps[st];
    args.clear();
    for (int s : step.in) args.push_back(&slots[s]);
    slots[step.out] = step.kernel(args);
    for (int s : step.in)
      if (last_use[s] == static_cast<int>(st) && p.producer[s] >= 0) slots[s] = Value{};
  }
  std::vector<at::Tensor> out;
  for (int s : want) out.push_back(tfjs::logical(slots[s]).contiguous());
  return out;
}

}  // namespace skelformer

// The DDPG family's training update (replay sample, observation normalisation, critic step,
// actor step, soft target updates) in one native call.
//
// It is rewdecomp/algos/lean.py's lean_update, with the sampling and normalisation of
// OffPolicyAgent._train_step in front, written with the same ATen kernels called in the same
// order with the same arguments, so its numbers equal the Python update's to the last bit
// (tests/test_native.py). What it removes is the Python interpreter and argument parsing around
// each of the update's ~130 kernel calls. rewdecomp/algos/native.py builds it on first use.
#include <torch/extension.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <utility>
#include <vector>

using at::Tensor;
using Tensors = std::vector<Tensor>;

namespace {

struct Dense {
  Tensor weight, weight_t, bias;
  bool relu;
};
using Layers = std::vector<Dense>;

// Each layer's input and output, for the backward pass.
struct Trace {
  Tensors inputs, outputs;
};

Layers make_layers(const Tensors& params, const std::vector<bool>& relu) {
  TORCH_CHECK(params.size() == 2 * relu.size(), "native update: ", params.size(),
              " parameters for ", relu.size(), " layers (expected a weight and a bias each)");
  Layers layers;
  for (size_t i = 0; i < relu.size(); ++i) {
    layers.push_back({params[2 * i], params[2 * i].t(), params[2 * i + 1], relu[i]});
  }
  return layers;
}

Tensor forward(const Layers& layers, Tensor x, Trace* trace) {
  for (const auto& layer : layers) {
    if (trace) trace->inputs.push_back(x);
    x = at::addmm(layer.bias, x, layer.weight_t);
    if (layer.relu) x.relu_();
    if (trace) trace->outputs.push_back(x);
  }
  return x;
}

// dL/dx (undefined without need_input) and, with need_params, [dW_1, db_1, dW_2, ...].
std::pair<Tensor, Tensors> backward(const Layers& layers, const Trace& trace, Tensor grad,
                                    bool need_input, bool need_params) {
  std::vector<std::pair<Tensor, Tensor>> pairs;
  for (int64_t i = static_cast<int64_t>(layers.size()) - 1; i >= 0; --i) {
    const auto& layer = layers[i];
    if (layer.relu) grad = at::threshold_backward(grad, trace.outputs[i], 0);
    if (need_params) pairs.emplace_back(at::mm(grad.t(), trace.inputs[i]), grad.sum(0));
    if (i > 0 || need_input) grad = at::mm(grad, layer.weight);
  }
  Tensors grads;
  for (auto it = pairs.rbegin(); it != pairs.rend(); ++it) {
    grads.push_back(it->first);
    grads.push_back(it->second);
  }
  return {need_input ? grad : Tensor(), grads};
}

// Rows idx of a contiguous float32 buffer field (capacity, ...), and with mean and scale
// ((x - mean) * scale).clamp(-clip, clip) of each: index_select, then the Python path's
// float32 subtraction, product and clamp per element, in one pass (the same numbers).
Tensor gather(const Tensor& field, const Tensor& idx, const Tensor* mean, const Tensor* scale,
              double clip) {
  TORCH_CHECK(field.scalar_type() == at::kFloat && field.is_contiguous(),
              "native update: buffer fields must be contiguous float32 tensors");
  const int64_t rows = idx.size(0);
  const int64_t width = field.dim() > 1 ? field.numel() / field.size(0) : 1;
  std::vector<int64_t> shape(field.sizes().begin(), field.sizes().end());
  shape[0] = rows;
  Tensor out = at::empty(shape, field.options());
  const float* src = field.data_ptr<float>();
  const int64_t* index = idx.data_ptr<int64_t>();
  float* dst = out.data_ptr<float>();
  const int64_t capacity = field.size(0);
  for (const Tensor* stat : {mean, scale}) {
    TORCH_CHECK(!stat || (stat->numel() == width && stat->is_contiguous() &&
                          stat->scalar_type() == at::kFloat),
                "native update: the normaliser's statistics must be contiguous float32 tensors ",
                "of the observation's width");
  }
  const float* m = mean ? mean->data_ptr<float>() : nullptr;
  const float* s = scale ? scale->data_ptr<float>() : nullptr;
  const float lo = static_cast<float>(-clip), hi = static_cast<float>(clip);
  for (int64_t r = 0; r < rows; ++r) {
    TORCH_CHECK(index[r] >= 0 && index[r] < capacity, "native update: index out of range");
    const float* row = src + index[r] * width;
    float* o = dst + r * width;
    if (!m) {
      std::memcpy(o, row, sizeof(float) * width);
      continue;
    }
    for (int64_t j = 0; j < width; ++j) {
      const float x = (row[j] - m[j]) * s[j];
      o[j] = std::isnan(x) ? x : std::min(std::max(x, lo), hi);
    }
  }
  return out;
}

struct Critic {
  Layers state, action, shared, heads;
  struct Traces {
    Trace state, action, shared, heads;
    int64_t width = 0;
  };

  Tensor forward(const Tensor& obs, const Tensor& act, Traces* t) const {
    Tensor s = ::forward(state, obs, t ? &t->state : nullptr);
    Tensor u = ::forward(action, act, t ? &t->action : nullptr);
    Tensor h = ::forward(shared, at::cat({s, u}, -1), t ? &t->shared : nullptr);
    if (t) t->width = s.size(-1);
    return ::forward(heads, h, t ? &t->heads : nullptr);
  }

  // dL/da and, with need_params, dL/dtheta in parameters() order.
  std::pair<Tensor, Tensors> backward(const Traces& t, const Tensor& grad_q,
                                      bool need_params) const {
    auto [g, head_grads] = ::backward(heads, t.heads, grad_q, true, need_params);
    auto [g_cat, shared_grads] = ::backward(shared, t.shared, g, true, need_params);
    using at::indexing::None;
    using at::indexing::Slice;
    Tensor g_s = g_cat.index({Slice(), Slice(None, t.width)});
    Tensor g_u = g_cat.index({Slice(), Slice(t.width, None)});
    Tensors grads;
    if (need_params && !state.empty()) {
      grads = ::backward(state, t.state, g_s, false, true).second;
    }
    Tensor g_a = g_u;
    if (!action.empty()) {
      auto [ga, action_grads] = ::backward(action, t.action, g_u, !need_params, need_params);
      g_a = ga;
      grads.insert(grads.end(), action_grads.begin(), action_grads.end());
    }
    grads.insert(grads.end(), shared_grads.begin(), shared_grads.end());
    grads.insert(grads.end(), head_grads.begin(), head_grads.end());
    return {g_a, grads};
  }
};

Critic make_critic(const std::vector<Tensors>& groups, const std::vector<std::vector<bool>>& relu) {
  TORCH_CHECK(groups.size() == 4 && relu.size() == 4,
              "native update: a critic is four layer groups (state, action, shared, heads)");
  return {make_layers(groups[0], relu[0]), make_layers(groups[1], relu[1]),
          make_layers(groups[2], relu[2]), make_layers(groups[3], relu[3])};
}

// An Adam optimiser's parameters and state, stepped as torch.optim.Adam(fused=True) steps.
struct Adam {
  Tensors params, exp_avgs, exp_avg_sqs, steps;

  void step(const Tensors& grads, double lr, double beta1, double beta2, double weight_decay,
            double eps, bool maximize) {
    // Adam.step's _foreach_add_(steps, 1): on the CPU one add_ per counter, each wrapping 1 in
    // a tensor; the float32 sum step + 1.0f written directly is the same number.
    for (auto& s : steps) {
      float* p = s.data_ptr<float>();
      *p = *p + 1.0f;
    }
    at::_fused_adam_(params, grads, exp_avgs, exp_avg_sqs, {}, steps, lr, beta1, beta2,
                     weight_decay, eps, false, maximize);
  }
};

struct AdamHyper {
  double lr, beta1, beta2, weight_decay, eps;
  bool maximize;
};

AdamHyper hyper(const std::vector<double>& h) {
  TORCH_CHECK(h.size() == 6, "native update: Adam settings are lr, beta1, beta2, weight decay, ",
              "eps, maximize");
  return {h[0], h[1], h[2], h[3], h[4], h[5] != 0.0};
}

}  // namespace

class NativeUpdate {
 public:
  NativeUpdate(const Tensors& actor, const std::vector<bool>& actor_relu,
               const std::vector<Tensors>& critic, const std::vector<std::vector<bool>>& critic_relu,
               const Tensors& actor_target, const std::vector<Tensors>& critic_target,
               const Tensors& actor_params, const Tensors& critic_params,
               const Tensors& actor_target_params, const Tensors& critic_target_params,
               const std::vector<Tensors>& actor_state, const std::vector<Tensors>& critic_state)
      : actor_(make_layers(actor, actor_relu)),
        actor_target_(make_layers(actor_target, actor_relu)),
        critic_(make_critic(critic, critic_relu)),
        critic_target_(make_critic(critic_target, critic_relu)),
        actor_params_(actor_params),
        critic_params_(critic_params),
        actor_target_params_(actor_target_params),
        critic_target_params_(critic_target_params) {
    TORCH_CHECK(actor_state.size() == 3 && critic_state.size() == 3,
                "native update: optimiser state is exp_avg, exp_avg_sq and step lists");
    actor_opt_ = {actor_params, actor_state[0], actor_state[1], actor_state[2]};
    critic_opt_ = {critic_params, critic_state[0], critic_state[1], critic_state[2]};
  }

  // pi(s) of one normalised observation (1, obs_dim) -> (act_dim,), as Actor.forward computes it
  // (nn.Linear's addmm, ReLU, tanh).
  Tensor policy(const Tensor& obs) const {
    at::NoGradGuard no_grad;
    return at::tanh(forward(actor_, obs, nullptr)).select(0, 0);
  }

  // buffer: obs, actions, rewards, next_obs, terminated (capacity-sized); norm: mean, scale
  // (empty: no normalisation); bounds: low, high (empty: no clamp). Returns the critic loss,
  // the actor loss, the per-head critic losses, the per-head mean Q and whether both losses
  // are finite.
  std::tuple<Tensor, Tensor, Tensor, Tensor, bool> train_step(
      const Tensors& buffer, int64_t size, int64_t batch_size, at::Generator generator,
      const Tensors& norm, double clip, const Tensor& weights, double gamma, double tau,
      const Tensors& bounds, const std::vector<double>& critic_adam,
      const std::vector<double>& actor_adam) {
    at::NoGradGuard no_grad;
    TORCH_CHECK(buffer.size() == 5, "native update: the buffer is five tensors");
    Tensor idx = at::randint(0, size, {batch_size}, generator, at::kLong);
    const Tensor* mean = norm.empty() ? nullptr : &norm[0];
    const Tensor* scale = norm.empty() ? nullptr : &norm[1];
    Tensor obs = gather(buffer[0], idx, mean, scale, clip);
    Tensor actions = gather(buffer[1], idx, nullptr, nullptr, clip);
    Tensor rewards = gather(buffer[2], idx, nullptr, nullptr, clip);
    Tensor next_obs = gather(buffer[3], idx, mean, scale, clip);
    Tensor terminated = gather(buffer[4], idx, nullptr, nullptr, clip);
    const double inv_batch = 1.0 / static_cast<double>(obs.size(0));

    Tensor next_a = at::tanh(forward(actor_target_, next_obs, nullptr));
    Tensor next_q = critic_target_.forward(next_obs, next_a, nullptr);
    Tensor mask = terminated.reshape({terminated.size(0), 1});
    Tensor y = rewards + at::mul(at::mul(at::rsub(mask, 1.0), gamma), next_q);
    if (!bounds.empty()) y = at::clamp(y, bounds[0], bounds[1]);
    Critic::Traces traces;
    Tensor q = critic_.forward(obs, actions, &traces);
    Tensor diff = q - y;
    Tensor per_head = diff.pow(2).mean(-2);
    Tensor critic_loss = per_head.sum();
    Tensor grad_q = diff.mul(2).mul(inv_batch);
    Tensors critic_grads = critic_.backward(traces, grad_q, true).second;
    auto c = hyper(critic_adam);
    critic_opt_.step(critic_grads, c.lr, c.beta1, c.beta2, c.weight_decay, c.eps, c.maximize);

    Trace actor_trace;
    Tensor a = at::tanh(forward(actor_, obs, &actor_trace));
    Critic::Traces pi_traces;
    Tensor q_pi = critic_.forward(obs, a, &pi_traces);
    Tensor actor_loss = (q_pi * weights).sum(-1).mean(-1).neg();
    Tensor grad_q_pi = at::full_like(q_pi, -inv_batch) * weights;
    Tensor grad_a = critic_.backward(pi_traces, grad_q_pi, false).first;
    Tensors actor_grads =
        backward(actor_, actor_trace, at::tanh_backward(grad_a, a), false, true).second;
    auto h = hyper(actor_adam);
    actor_opt_.step(actor_grads, h.lr, h.beta1, h.beta2, h.weight_decay, h.eps, h.maximize);

    at::_foreach_lerp_(actor_target_params_, actor_params_, tau);
    at::_foreach_lerp_(critic_target_params_, critic_params_, tau);
    bool finite = at::isfinite(at::stack({critic_loss, actor_loss})).all().item<bool>();
    return {critic_loss, actor_loss, per_head, q.mean(-2), finite};
  }

 private:
  Layers actor_, actor_target_;
  Critic critic_, critic_target_;
  Tensors actor_params_, critic_params_, actor_target_params_, critic_target_params_;
  Adam actor_opt_, critic_opt_;
};

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  pybind11::class_<NativeUpdate>(m, "NativeUpdate")
      .def(pybind11::init<const Tensors&, const std::vector<bool>&, const std::vector<Tensors>&,
                          const std::vector<std::vector<bool>>&, const Tensors&,
                          const std::vector<Tensors>&, const Tensors&, const Tensors&,
                          const Tensors&, const Tensors&, const std::vector<Tensors>&,
                          const std::vector<Tensors>&>())
      .def("train_step", &NativeUpdate::train_step)
      .def("policy", &NativeUpdate::policy);
}

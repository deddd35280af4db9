// GCC 12 false positive inside its AVX-512 intrinsics (_mm512_undefined_ps, GCC bug 105593).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include "ddpg/agent.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include "tdctm/util/binary.hpp"
#include "tdctm/util/hash.hpp"

namespace tdctm::ddpg {

namespace {

// ---------------------------------------------------------------------------------------------
// The network streams: util/binary.hpp's little-endian fields and checksum. A byte-order mark
// makes a file from a big-endian machine fail loudly instead of loading garbage.

constexpr std::uint32_t kFormatVersion = 1;
constexpr std::uint32_t kByteOrderMark = 0x01020304u;
constexpr char kAgentMagic[16] = {'t', 'd', 'c', 't', 'm', '.', 'd', 'd',
                                  'p', 'g', '.', 'a', 'g', 'e', 'n', 't'};
constexpr char kActorMagic[16] = {'t', 'd', 'c', 't', 'm', '.', 'd', 'd',
                                  'p', 'g', '.', 'a', 'c', 't', 'o', 'r'};
constexpr std::uint64_t kMaxHiddenLayers = 64;

using Writer = util::ByteWriter;
using Reader = util::ByteReader;

void write_rng(Writer& w, const util::Rng& r) {
  w.u64(r.seed());
  w.u64(r.stream());
  w.u64(r.counter());
}

// Reads exactly n bytes or throws a "truncated" error naming what was being read.
void read_exact(std::istream& in, char* dst, std::size_t n, const char* what, const char* part) {
  in.read(dst, static_cast<std::streamsize>(n));
  const auto got = static_cast<std::size_t>(in.gcount());
  if (got != n)
    throw std::runtime_error(std::string(what) + ": stream truncated in the " + part + " (got " +
                             std::to_string(got) + " of " + std::to_string(n) + " bytes)");
}

// Header: magic, version, byte-order mark, dimensions (as u64), payload size.
struct Header {
  std::vector<std::uint64_t> dims;
  std::uint64_t payload_bytes = 0;
};

std::vector<std::uint64_t> agent_dims(const AgentOptions& o, bool actor_only) {
  std::vector<std::uint64_t> d = {static_cast<std::uint64_t>(o.state_dim),
                                  static_cast<std::uint64_t>(o.action_dim),
                                  static_cast<std::uint64_t>(o.hidden.size())};
  for (Index h : o.hidden) d.push_back(static_cast<std::uint64_t>(h));
  if (!actor_only) {
    d.push_back(static_cast<std::uint64_t>(o.variant));
    d.push_back(static_cast<std::uint64_t>(o.batch_size));
    d.push_back(static_cast<std::uint64_t>(o.replay_capacity));
  }
  return d;
}

std::string dims_name(std::size_t i, std::size_t n_hidden, bool actor_only) {
  if (i == 0) return "state_dim";
  if (i == 1) return "action_dim";
  if (i == 2) return "number of hidden layers";
  if (i < 3 + n_hidden) return "hidden[" + std::to_string(i - 3) + "]";
  if (actor_only) return "dimension " + std::to_string(i);
  static const char* kTail[] = {"variant", "batch_size", "replay_capacity"};
  return kTail[i - 3 - n_hidden];
}

void write_file(std::ostream& out, const char (&magic)[16], const std::vector<std::uint64_t>& dims,
                const std::string& payload, const char* what) {
  std::string buf;
  buf.reserve(64 + dims.size() * 8 + payload.size());
  Writer w(buf);
  w.bytes({magic, 16});
  w.pod(kFormatVersion);
  w.pod(kByteOrderMark);
  for (std::uint64_t d : dims) w.u64(d);
  w.u64(payload.size());
  w.bytes(payload);
  w.seal();
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) throw std::runtime_error(std::string(what) + ": write failed");
}

// Reads and checks the header against `expected` dims, the payload (at most max_payload bytes)
// and the checksum. Returns the payload.
std::string read_file(std::istream& in, const char (&magic)[16], const char (&other_magic)[16],
                      const std::vector<std::uint64_t>& expected, std::size_t n_hidden,
                      bool actor_only, std::uint64_t max_payload, const char* what) {
  std::string head(16, '\0');
  read_exact(in, head.data(), 16, what, "magic");
  if (std::memcmp(head.data(), magic, 16) != 0) {
    if (std::memcmp(head.data(), other_magic, 16) == 0)
      throw std::runtime_error(
          std::string(what) + ": this is a " +
          (actor_only ? "full agent checkpoint; use load()" : "actor-only file; use load_actor()"));
    throw std::runtime_error(std::string(what) + ": bad magic, not a tdctm DDPG " +
                             (actor_only ? "actor file" : "agent checkpoint"));
  }
  auto read_pod = [&](auto& v, const char* part) {
    const std::size_t at = head.size();
    head.resize(at + sizeof(v));
    read_exact(in, head.data() + at, sizeof(v), what, part);
    std::memcpy(&v, head.data() + at, sizeof(v));
  };
  std::uint32_t version = 0, bom = 0;
  read_pod(version, "header");
  if (version != kFormatVersion)
    throw std::runtime_error(std::string(what) + ": unsupported format version " +
                             std::to_string(version) + " (this build reads " +
                             std::to_string(kFormatVersion) + ")");
  read_pod(bom, "header");
  if (bom != kByteOrderMark)
    throw std::runtime_error(std::string(what) +
                             ": byte order mark mismatch (written on a "
                             "machine of another byte order, or corrupted)");
  for (std::size_t i = 0; i < expected.size(); ++i) {
    std::uint64_t d = 0;
    read_pod(d, "header");
    if (d != expected[i]) {
      if (i == 2 && d > kMaxHiddenLayers)
        throw std::runtime_error(std::string(what) + ": implausible number of hidden layers " +
                                 std::to_string(d) + " (corrupted)");
      throw std::runtime_error(std::string(what) +
                               ": dimension mismatch: " + dims_name(i, n_hidden, actor_only) +
                               " is " + std::to_string(d) + " in the stream but " +
                               std::to_string(expected[i]) + " in this agent");
    }
  }
  std::uint64_t payload_bytes = 0;
  read_pod(payload_bytes, "header");
  if (payload_bytes > max_payload)
    throw std::runtime_error(std::string(what) + ": payload size " + std::to_string(payload_bytes) +
                             " exceeds the maximum " + std::to_string(max_payload) +
                             " for these dimensions (corrupted)");
  std::string payload(static_cast<std::size_t>(payload_bytes), '\0');
  read_exact(in, payload.data(), payload.size(), what, "payload");
  std::uint64_t stored = 0;
  {
    char buf[8];
    read_exact(in, buf, 8, what, "checksum");
    std::memcpy(&stored, buf, 8);
  }
  const std::uint64_t computed =
      util::fnv1a(payload.data(), payload.size(), util::fnv1a(head.data(), head.size()));
  if (stored != computed) {
    std::ostringstream msg;
    msg << what << ": checksum mismatch (stored " << std::hex << stored << ", computed " << computed
        << "): the stream is corrupted";
    throw std::runtime_error(msg.str());
  }
  return payload;
}

// DDPG and TD3: a tanh layer of action_dim; SAC: a linear layer of the means and raw log
// standard deviations (2 action_dim), squashed by sac_sample.
Mlp make_actor(const AgentOptions& o) {
  const bool sac = o.variant == Variant::kSac;
  std::vector<Index> sizes = {o.state_dim};
  sizes.insert(sizes.end(), o.hidden.begin(), o.hidden.end());
  sizes.push_back(sac ? 2 * o.action_dim : o.action_dim);
  std::vector<Activation> acts(o.hidden.size(), Activation::kRelu);
  acts.push_back(sac ? Activation::kIdentity : Activation::kTanh);
  return Mlp(sizes, acts);
}

Mlp make_critic(const AgentOptions& o) {
  std::vector<Index> sizes = {o.state_dim + o.action_dim};
  sizes.insert(sizes.end(), o.hidden.begin(), o.hidden.end());
  sizes.push_back(1);
  std::vector<Activation> acts(o.hidden.size(), Activation::kRelu);
  acts.push_back(Activation::kIdentity);
  return Mlp(sizes, acts);
}

const AgentOptions& checked(const AgentOptions& o) {
  std::string error;
  if (!o.is_valid(&error)) throw std::invalid_argument("AgentOptions: " + error);
  return o;
}

}  // namespace

const char* to_string(Variant v) {
  switch (v) {
    case Variant::kDdpg:
      return "ddpg";
    case Variant::kTd3:
      return "td3";
    case Variant::kSac:
      return "sac";
  }
  return "?";
}

bool AgentOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  auto num = [](auto v) {
    std::ostringstream s;
    s << v;
    return s.str();
  };
  if (state_dim <= 0) return fail("state_dim = " + num(state_dim) + ", must be > 0");
  if (action_dim <= 0) return fail("action_dim = " + num(action_dim) + ", must be > 0");
  if (hidden.empty()) return fail("hidden is empty, need at least one hidden layer");
  if (hidden.size() > kMaxHiddenLayers)
    return fail("hidden has " + num(hidden.size()) + " layers, at most " + num(kMaxHiddenLayers));
  for (std::size_t i = 0; i < hidden.size(); ++i)
    if (hidden[i] <= 0) return fail("hidden[" + num(i) + "] = " + num(hidden[i]) + ", must be > 0");
  if (batch_size <= 0) return fail("batch_size = " + num(batch_size) + ", must be > 0");
  if (!(gamma >= 0.0f && gamma <= 1.0f))
    return fail("gamma = " + num(gamma) + ", must be in [0, 1]");
  if (!(tau > 0.0f && tau <= 1.0f)) return fail("tau = " + num(tau) + ", must be in (0, 1]");
  if (!(actor_lr > 0.0 && std::isfinite(actor_lr)))
    return fail("actor_lr = " + num(actor_lr) + ", must be > 0");
  if (!(critic_lr > 0.0 && std::isfinite(critic_lr)))
    return fail("critic_lr = " + num(critic_lr) + ", must be > 0");
  if (replay_capacity <= 0)
    return fail("replay_capacity = " + num(replay_capacity) + ", must be > 0");
  if (warmup < 0) return fail("warmup = " + num(warmup) + ", must be >= 0");
  if (warmup >= replay_capacity)
    return fail("warmup = " + num(warmup) + ", must be < replay_capacity = " +
                num(replay_capacity) + " (updates start once the buffer holds more than warmup)");
  if (variant != Variant::kDdpg && variant != Variant::kTd3 && variant != Variant::kSac)
    return fail("variant = " + num(static_cast<int>(variant)) + " is not ddpg, td3 or sac");
  if (!(init_alpha > 0.0 && std::isfinite(init_alpha)))
    return fail("init_alpha = " + num(init_alpha) + ", must be > 0");
  if (!(alpha_lr >= 0.0 && std::isfinite(alpha_lr)))
    return fail("alpha_lr = " + num(alpha_lr) + ", must be >= 0 (0 keeps alpha fixed)");
  if (std::isinf(target_entropy))
    return fail("target_entropy = " + num(target_entropy) + ", must be finite (NaN: -action_dim)");
  if (!(target_noise_std >= 0.0f))
    return fail("target_noise_std = " + num(target_noise_std) + ", must be >= 0");
  if (!(target_noise_clip >= 0.0f))
    return fail("target_noise_clip = " + num(target_noise_clip) + ", must be >= 0");
  if (policy_delay < 1) return fail("policy_delay = " + num(policy_delay) + ", must be >= 1");
  return true;
}

// ---------------------------------------------------------------------------------------------
// Losses

float critic_loss_and_grad(const Mlp& critic, MlpWorkspace& ws, const ConstMatrixRef& critic_in,
                           const ConstMatrixRef& y, Matrix& dq) {
  const Matrix& q = forward(critic, ws, critic_in);
  const float loss = mse_loss(q, y, dq);
  backward(critic, ws, dq, BackwardRequest{true, 0, 0});
  return loss;
}

// ---------------------------------------------------------------------------------------------
// Agent

DdpgAgent::DdpgAgent(const AgentOptions& options)
    : options_(checked(options)),
      state_dim_(options.state_dim),
      action_dim_(options.action_dim),
      scratch_(std::make_shared<GemmScratch>()),
      actor_(make_actor(options)),
      target_actor_(actor_),
      actor_opt_(actor_.num_params(), AdamOptions{options.actor_lr}),
      replay_(options.state_dim, options.action_dim, options.replay_capacity),
      rng_(options.seed, 1),
      explore_rng_(options.seed, 2),
      actor_ws_(actor_, options.batch_size, scratch_),
      target_actor_ws_(actor_, options.batch_size, scratch_),
      act_ws_(actor_, 1, scratch_),
      critic_in_(Matrix::Zero(options.state_dim + options.action_dim, options.batch_size)),
      target_in_(Matrix::Zero(options.state_dim + options.action_dim, options.batch_size)),
      rewards_(Matrix::Zero(1, options.batch_size)),
      dones_(Matrix::Zero(1, options.batch_size)),
      y_(Matrix::Zero(1, options.batch_size)),
      dq_(Matrix::Zero(1, options.batch_size)),
      log_alpha_(Vector::Constant(1, static_cast<float>(std::log(options.init_alpha)))),
      alpha_opt_(1, AdamOptions{options.alpha_lr > 0 ? options.alpha_lr : 1.0}),
      last_critic_loss_(std::numeric_limits<float>::quiet_NaN()),
      last_actor_loss_(std::numeric_limits<float>::quiet_NaN()) {
  if (options_.variant == Variant::kSac) {
    eps_ = Matrix::Zero(action_dim_, options_.batch_size);
    a_pi_ = Matrix::Zero(action_dim_, options_.batch_size);
    logp_ = Matrix::Zero(1, options_.batch_size);
    da_ = Matrix::Zero(action_dim_, options_.batch_size);
    dout_ = Matrix::Zero(2 * action_dim_, options_.batch_size);
    dq2_ = Matrix::Zero(1, options_.batch_size);
    act_eps_ = Matrix::Zero(action_dim_, 1);
  }
  // Initialisation has its own stream (0), so it does not shift sampling or noise.
  util::Rng init_rng(options_.seed, 0);
  actor_.init_uniform_fan_in(init_rng, options_.final_layer_init);
  target_actor_.copy_from(actor_);
  critics_.reserve(num_critics());
  target_critics_.reserve(num_critics());
  critic_opts_.reserve(num_critics());
  critic_ws_.reserve(num_critics());
  target_critic_ws_.reserve(num_critics());
  for (int i = 0; i < num_critics(); ++i) {
    critics_.push_back(make_critic(options_));
    critics_.back().init_uniform_fan_in(init_rng, options_.final_layer_init);
    target_critics_.push_back(critics_.back());
    critic_opts_.emplace_back(critics_.back().num_params(), AdamOptions{options_.critic_lr});
    critic_ws_.emplace_back(critics_.back(), options_.batch_size, scratch_);
    target_critic_ws_.emplace_back(critics_.back(), options_.batch_size, scratch_);
  }
}

void deterministic_action(const Mlp& actor, const float* y, float* u) {
  const Index n = action_dim_of(actor);
  if (actor.activations().back() == Activation::kTanh)
    std::copy(y, y + n, u);
  else
    for (Index i = 0; i < n; ++i) u[i] = std::tanh(y[i]);
}

void DdpgAgent::act(const float* state, float* action_out) {
  const Eigen::Map<const Matrix> s(state, state_dim_, 1);
  const Matrix& a = forward(actor_, act_ws_, s);
  deterministic_action(actor_, a.data(), action_out);
}

void DdpgAgent::act_explore(const float* state, float noise_std, float* action_out) {
  if (options_.variant == Variant::kSac) {
    // SAC explores by its own policy: a sample of pi(.|s); noise_std plays no part.
    const Eigen::Map<const Matrix> s(state, state_dim_, 1);
    const Matrix& out = forward(actor_, act_ws_, s);
    for (Index i = 0; i < action_dim_; ++i) act_eps_(i, 0) = static_cast<float>(explore_rng_.normal());
    Eigen::Map<Matrix> a(action_out, action_dim_, 1);
    float logp = 0;
    sac_sample(out, act_eps_, a, Eigen::Map<Matrix>(&logp, 1, 1));
    return;
  }
  act(state, action_out);
  add_noise(noise_std, action_out);
}

double DdpgAgent::alpha() const {
  return options_.variant == Variant::kSac ? std::exp(static_cast<double>(log_alpha_[0])) : 0.0;
}

void DdpgAgent::add_noise(float noise_std, float* action) {
  for (Index i = 0; i < action_dim_; ++i) {
    const float scale = i < static_cast<Index>(options_.noise_scale.size()) ? options_.noise_scale[i] : 1.0f;
    const float a = action[i] + scale * noise_std * static_cast<float>(explore_rng_.normal());
    action[i] = std::clamp(a, -1.0f, 1.0f);
  }
}

void DdpgAgent::store(const float* state, const float* action, float reward,
                      const float* next_state, bool done) {
  replay_.store(state, action, reward, next_state, done);
}

bool DdpgAgent::ready() const { return replay_.size() > options_.warmup; }

bool DdpgAgent::update() {
  if (!ready()) return false;
  return options_.variant == Variant::kSac ? update_sac() : update_ddpg_td3();
}

double DdpgAgent::flops_per_update() const {
  const Index b = options_.batch_size;
  const Mlp& c = critics_[0];
  double f = actor_.forward_flops(b);                                        // mu'(s')
  f += num_critics() * c.forward_flops(b);                                   // Q'(s', a')
  f += num_critics() * (c.forward_flops(b) + c.backward_flops(b, true, 0));  // critic step
  const double actor_step = actor_.forward_flops(b) + c.forward_flops(b) +
                            c.backward_flops(b, false, action_dim_) +
                            actor_.backward_flops(b, true, 0);
  if (options_.variant == Variant::kSac) {
    // pi(s') and both Q'(s', a'); the critic steps; the actor step through both critics.
    const double sac_actor = actor_.forward_flops(b) + 2 * c.forward_flops(b) +
                             2 * c.backward_flops(b, false, action_dim_) +
                             actor_.backward_flops(b, true, 0);
    return f + sac_actor;
  }
  const int delay = options_.variant == Variant::kTd3 ? options_.policy_delay : 1;
  return f + actor_step / delay;
}

// ---------------------------------------------------------------------------------------------
// Checkpoints

namespace {

Index replay_floats_per_transition(const ReplayBuffer& r) {
  return 2 * r.state_dim() + r.action_dim() + 2;
}

}  // namespace

void DdpgAgent::save(std::ostream& out) const {
  std::string payload;
  Writer w(payload);
  w.i64(updates_);
  w.i64(actor_updates_);
  w.pod(last_critic_loss_);
  w.pod(last_actor_loss_);
  write_rng(w, rng_);
  write_rng(w, explore_rng_);
  auto net = [&](const Mlp& m) { w.floats(m.params().data(), m.num_params()); };
  auto opt = [&](const Adam& a) {
    w.i64(a.step_count());
    w.floats(a.first_moment().data(), a.num_params());
    w.floats(a.second_moment().data(), a.num_params());
  };
  net(actor_);
  net(target_actor_);
  opt(actor_opt_);
  for (int i = 0; i < num_critics(); ++i) {
    net(critics_[i]);
    net(target_critics_[i]);
    opt(critic_opts_[i]);
  }
  if (options_.variant == Variant::kSac) {
    w.floats(log_alpha_.data(), 1);
    opt(alpha_opt_);
  }
  const Index n = replay_.size();
  w.u64(static_cast<std::uint64_t>(n));
  w.u64(static_cast<std::uint64_t>(replay_.position()));
  // The first n columns of each column-major matrix are contiguous.
  w.floats(replay_.states().data(), state_dim_ * n);
  w.floats(replay_.actions().data(), action_dim_ * n);
  w.floats(replay_.rewards().data(), n);
  w.floats(replay_.next_states().data(), state_dim_ * n);
  w.floats(replay_.dones().data(), n);
  write_file(out, kAgentMagic, agent_dims(options_, false), payload, "DdpgAgent::save");
}

void DdpgAgent::load(std::istream& in) {
  const char* what = "DdpgAgent::load";
  // Size of everything but the replay contents, then the replay's maximum.
  // Networks: parameters, target parameters, Adam m and v for the actor and each critic.
  const auto nets = static_cast<std::uint64_t>(4 * actor_.num_params() +
                                               Index{num_critics()} * 4 * critics_[0].num_params());
  // Counters, losses, two random streams, Adam step counts, networks, replay fill and position.
  constexpr std::uint64_t kWord = 8, kFloat = 4;
  // SAC: log alpha, its Adam step count and moments.
  const bool sac = options_.variant == Variant::kSac;
  const std::uint64_t adam_steps = 1 + static_cast<std::uint64_t>(num_critics()) + (sac ? 1 : 0);
  const std::uint64_t fixed =
      (2 + 6 + adam_steps + 2) * kWord + (2 + nets + (sac ? 3 : 0)) * kFloat;
  const std::uint64_t per_transition =
      static_cast<std::uint64_t>(replay_floats_per_transition(replay_)) * 4;
  const std::uint64_t max_payload =
      fixed + per_transition * static_cast<std::uint64_t>(replay_.capacity());
  const std::string payload = read_file(in, kAgentMagic, kActorMagic, agent_dims(options_, false),
                                        options_.hidden.size(), false, max_payload, what);
  if (payload.size() < fixed || (payload.size() - fixed) % per_transition != 0)
    throw std::runtime_error(std::string(what) + ": payload size " +
                             std::to_string(payload.size()) + " does not match the dimensions");
  const Index n = static_cast<Index>((payload.size() - fixed) / per_transition);

  // Everything is checked; read into the agent.
  Reader r(payload, what);
  const std::int64_t updates = r.i64();
  const std::int64_t actor_updates = r.i64();
  const float critic_loss = r.pod<float>();
  const float actor_loss = r.pod<float>();
  std::uint64_t rng_state[6];
  for (auto& v : rng_state) v = r.u64();
  // Replay fill and position sit right after the networks; check them before changing anything.
  const std::size_t replay_at = fixed - 2 * kWord;
  std::uint64_t size = 0, position = 0;
  std::memcpy(&size, payload.data() + replay_at, 8);
  std::memcpy(&position, payload.data() + replay_at + 8, 8);
  const auto cap = static_cast<std::uint64_t>(replay_.capacity());
  if (size != static_cast<std::uint64_t>(n) || position >= cap || (size < cap && position != size))
    throw std::runtime_error(std::string(what) + ": replay fill " + std::to_string(size) +
                             " / position " + std::to_string(position) +
                             " inconsistent with the payload (" + std::to_string(n) +
                             " transitions, capacity " + std::to_string(cap) + ")");
  if (updates < 0 || actor_updates < 0 || actor_updates > updates)
    throw std::runtime_error(std::string(what) + ": inconsistent update counters");

  auto net = [&](Mlp& m) { r.floats(m.params().data(), m.num_params()); };
  auto opt = [&](Adam& a) {
    a.set_step_count(r.i64());
    r.floats(a.first_moment().data(), a.num_params());
    r.floats(a.second_moment().data(), a.num_params());
  };
  net(actor_);
  net(target_actor_);
  opt(actor_opt_);
  for (int i = 0; i < num_critics(); ++i) {
    net(critics_[i]);
    net(target_critics_[i]);
    opt(critic_opts_[i]);
  }
  if (sac) {
    r.floats(log_alpha_.data(), 1);
    opt(alpha_opt_);
  }
  r.u64();
  r.u64();
  r.floats(replay_.mutable_states().data(), state_dim_ * n);
  r.floats(replay_.mutable_actions().data(), action_dim_ * n);
  r.floats(replay_.mutable_rewards().data(), n);
  r.floats(replay_.mutable_next_states().data(), state_dim_ * n);
  r.floats(replay_.mutable_dones().data(), n);
  replay_.restore_fill(n, static_cast<Index>(position));
  updates_ = updates;
  actor_updates_ = actor_updates;
  last_critic_loss_ = critic_loss;
  last_actor_loss_ = actor_loss;
  rng_ = util::Rng(rng_state[0], rng_state[1]);
  rng_.set_counter(rng_state[2]);
  explore_rng_ = util::Rng(rng_state[3], rng_state[4]);
  explore_rng_.set_counter(rng_state[5]);
}

void DdpgAgent::save_actor(std::ostream& out) const { save_actor_params(out, actor_.params()); }

void DdpgAgent::save_actor_params(std::ostream& out, const Vector& params) const {
  if (params.size() != actor_.num_params())
    throw std::invalid_argument("save_actor_params: " + std::to_string(params.size()) +
                                " parameters, the actor has " + std::to_string(actor_.num_params()));
  std::string payload;
  Writer w(payload);
  w.floats(params.data(), actor_.num_params());
  write_file(out, kActorMagic, agent_dims(options_, true), payload, "DdpgAgent::save_actor");
}

void DdpgAgent::load_actor(std::istream& in) {
  const char* what = "DdpgAgent::load_actor";
  const std::uint64_t bytes = static_cast<std::uint64_t>(actor_.num_params()) * 4;
  const std::string payload = read_file(in, kActorMagic, kAgentMagic, agent_dims(options_, true),
                                        options_.hidden.size(), true, bytes, what);
  if (payload.size() != bytes)
    throw std::runtime_error(std::string(what) + ": payload has " + std::to_string(payload.size()) +
                             " bytes, the actor needs " + std::to_string(bytes));
  Reader r(payload, what);
  r.floats(actor_.params().data(), actor_.num_params());
  target_actor_.copy_from(actor_);
}

}  // namespace tdctm::ddpg

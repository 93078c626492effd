#include "lamem/model.h"

#include <chrono>

#include "lamem/model_parts.h"
#include "services/memory/vault_store.h"

namespace lamem {
namespace {
using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

}  // namespace

struct Episode::Memory {
  std::unique_ptr<memory::MemoryModule> module;
};

Model::Model(std::unique_ptr<Parts> parts) : parts_(std::move(parts)) {}
Model::~Model() = default;

Status Model::Load(const std::string& checkpoint_dir, std::unique_ptr<Model>* out,
                   std::unique_ptr<VaultPersistence> vaults) {
  auto p = std::make_unique<Parts>();
  LAMEM_RETURN_IF_ERROR(weights::OpenCheckpoint(checkpoint_dir, &p->ckpt));
  const ModelConfig& c = p->ckpt.config;
  p->summary = c.Summary();
  p->consumption = MemoryConsumption::Create(c);
  LAMEM_RETURN_IF_ERROR(p->encoder.Load(p->ckpt));
  if (c.memory.use_short || c.memory.use_long) {
    memory::MemoryDims dims;
    LAMEM_RETURN_IF_ERROR(memory::MemoryDims::FromConfig(c, &dims));
    LAMEM_RETURN_IF_ERROR(memory::MemoryModel::Load(dims, *p->ckpt.weights, &p->memory));
  }
  LAMEM_RETURN_IF_ERROR(p->weaver.Load(*p->ckpt.weights, c));
  LAMEM_RETURN_IF_ERROR(p->expert.Load(*p->ckpt.weights, c));
  LAMEM_RETURN_IF_ERROR(
      action_expert::LoadActionStats(p->ckpt.statistics_path, "", c.action_expert.action_dim, &p->stats));
  p->no_rows.Resize(0, c.llm.hidden);
  p->vaults = std::move(vaults);
  out->reset(new Model(std::move(p)));
  return Status::Ok();
}

const std::string& Model::id() const { return parts_->ckpt.config.name; }
const std::string& Model::summary() const { return parts_->summary; }
bool Model::uses_memory() const { return parts_->memory != nullptr; }

Status Model::Warmup() {
  Parts& p = *parts_;
  const ModelConfig& c = p.ckpt.config;
  LAMEM_RETURN_IF_ERROR(p.encoder.Warmup());
  const int h = c.llm.hidden;
  // The longest memory rows the checkpoint can weave or send, so scratch is sized once.
  const MemoryConsumption& m = *p.consumption;
  nn::Mat prompt(12, h), x(c.NumPatches(), h), st(c.NumStateTokens(), h), ms(m.ReadRows(false).max, h),
      ml(m.ReadRows(true).max, h);
  LAMEM_RETURN_IF_ERROR(p.weaver.ForwardStep(prompt, x, st, ms, ml, &p.z));
  nn::Mat z(c.llm.n_action_queries, h), ps(m.PolicyRows(false).max, h), pl(m.PolicyRows(true).max, h);
  return p.expert.Sample(z, ps, pl, 0, &p.actions);
}

Status Model::OpenEpisode(int64_t episode_id, std::unique_ptr<Episode>* out) {
  Parts& p = *parts_;
  if (p.open.count(episode_id)) {
    return {ErrorCode::kDuplicate, "episode " + std::to_string(episode_id) + " is open already"};
  }
  std::unique_ptr<Episode> e(new Episode(&p, episode_id));
  e->memory_ = std::make_unique<Episode::Memory>();
  if (p.memory) e->memory_->module = std::make_unique<memory::MemoryModule>(p.memory.get());
  if (p.vaults) {
    memory::StoredEpisode stored;
    bool found = false;
    LAMEM_RETURN_IF_ERROR(p.vaults->Load(episode_id, &stored, &found));
    if (found) {
      if (e->memory_->module) {
        LAMEM_RETURN_IF_ERROR(
            e->memory_->module->Import(stored.short_vault, stored.long_vault, stored.last_written_step));
      }
      e->next_step_ = stored.last_written_step + 1;
      e->instruction_ = stored.instruction;
    }
  }
  p.open.insert(episode_id);
  *out = std::move(e);
  return Status::Ok();
}

Episode::Episode(Model::Parts* parts, int64_t id) : parts_(parts), id_(id) {}

Episode::~Episode() {
  parts_->encoder.EndEpisode(id_);
  parts_->open.erase(id_);
}

Status Episode::Step(const Observation& obs, int64_t seed, ActionChunk* out) {
  Model::Parts& p = *parts_;
  const ModelConfig& c = p.ckpt.config;
  const int32_t t = next_step_;
  memory::MemoryModule* module = memory_->module.get();
  auto t0 = Clock::now();

  // Encoder (Sec. 3.3): X_t, I, s_t. The message form gives the same
  // validation the encoder service applies at its edge.
  msg::Observation m;
  m.episode_id = id_;
  m.step = t;
  m.seed = seed;
  m.instruction = obs.instruction;
  m.image_format = static_cast<uint8_t>(obs.format);
  m.width = obs.width;
  m.height = obs.height;
  m.image = obs.image;
  m.state = obs.state;
  encoder::EncodedViews v;
  LAMEM_RETURN_IF_ERROR(p.encoder.Encode(m, &v));
  auto t1 = Clock::now();

  // Memory read over the vaults holding steps < t (eq. 6-8), and the
  // curator's unit of X_t for this step's write (eq. 3).
  const nn::Mat* m_short = &p.no_rows;
  const nn::Mat* m_long = &p.no_rows;
  if (module) {
    LAMEM_RETURN_IF_ERROR(module->Read(t, *v.visual, *v.instruction, &p.readout));
    LAMEM_RETURN_IF_ERROR(module->Curate(t, *v.visual, &p.unit));
    m_short = &p.readout.m_short;
    m_long = &p.readout.m_long;
  }
  auto t2 = Clock::now();

  // Weaver (eq. 9): Z_action.
  LAMEM_RETURN_IF_ERROR(p.weaver.ForwardStep(*v.instruction, *v.visual, *v.state, *m_short, *m_long, &p.z));
  auto t3 = Clock::now();

  // Action expert (eq. 10): the memory rows reach the DiT only where the
  // memory consumption conditions the policy on them (the Table-4 ablations).
  const bool policy_side = p.consumption->ToActionExpert();
  LAMEM_RETURN_IF_ERROR(p.expert.Sample(p.z, policy_side ? *m_short : p.no_rows, policy_side ? *m_long : p.no_rows,
                                        static_cast<uint64_t>(seed), &p.actions));
  LAMEM_RETURN_IF_ERROR(action_expert::Unnormalize(p.stats, &p.actions));
  auto t4 = Clock::now();

  // Memory write (eq. 3-5), last: a step that failed before left the vaults as they were.
  if (module) {
    memory::VaultSnapshot before_short, before_long;
    if (p.vaults) {
      before_short = module->short_vault().Export();
      before_long = module->long_vault().Export();
    }
    LAMEM_RETURN_IF_ERROR(module->WriteUnits(t, p.unit, p.z));
    if (p.vaults) {
      memory::StoredEpisode s;
      s.episode_id = id_;
      s.open = true;
      s.last_written_step = t;
      s.seed = seed;
      s.instruction = obs.instruction;
      s.short_vault = module->short_vault().Export();
      s.long_vault = module->long_vault().Export();
      if (Status st = p.vaults->Save(s); !st.ok()) {
        LAMEM_RETURN_IF_ERROR(module->Import(before_short, before_long, t - 1));
        return st;
      }
    }
  }
  auto t5 = Clock::now();

  out->horizon = p.actions.rows();
  out->dim = p.actions.cols();
  out->actions.assign(p.actions.data(), p.actions.data() + p.actions.size());
  out->representation = c.action_space.representation == ActionRepresentation::kAbsolute
                            ? ActionChunk::Representation::kAbsolute
                            : ActionChunk::Representation::kDelta;
  times_ = {Ms(t0, t1), Ms(t1, t2), Ms(t2, t3), Ms(t4, t5), Ms(t3, t4)};
  instruction_ = obs.instruction;
  ++next_step_;
  return Status::Ok();
}

namespace {
class SqliteVaults : public VaultPersistence {
 public:
  explicit SqliteVaults(std::unique_ptr<memory::VaultStore> store) : store_(std::move(store)) {}
  Status Save(const memory::StoredEpisode& e) override { return store_->SaveEpisode(e); }
  Status Load(int64_t episode_id, memory::StoredEpisode* out, bool* found) override {
    Status s = store_->LoadEpisode(episode_id, out);
    *found = s.ok();
    return s.code() == ErrorCode::kUnknownEpisode ? Status::Ok() : s;
  }

 private:
  std::unique_ptr<memory::VaultStore> store_;
};
}  // namespace

Status OpenSqliteVaults(const std::string& path, std::unique_ptr<VaultPersistence>* out) {
  std::unique_ptr<memory::VaultStore> store;
  LAMEM_RETURN_IF_ERROR(memory::VaultStore::Open(path, false, &store));
  *out = std::make_unique<SqliteVaults>(std::move(store));
  return Status::Ok();
}

}  // namespace lamem

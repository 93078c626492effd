// MemoryConsumption::Create: the one place that reads memory.consumer and
// picks its implementation (common/model/memory_consumption.h).
#include "common/model/consumers/policy_side_memory.h"
#include "common/model/consumers/raw_retrieval_conditioning.h"
#include "common/model/consumers/woven_memory.h"
#include "common/model/consumers/woven_raw_units.h"
#include "common/model/memory_consumption.h"

namespace lamem {

std::unique_ptr<const MemoryConsumption> MemoryConsumption::Create(const ModelConfig& c) {
  return Create(c.memory, c.llm.n_action_queries);
}

std::unique_ptr<const MemoryConsumption> MemoryConsumption::Create(const MemoryConfig& m, int n_action_queries) {
  switch (m.consumer) {
    case MemoryConsumer::kPolicySide:
      return std::make_unique<PolicySideMemory>(m, n_action_queries);
    case MemoryConsumer::kRawRetrieval:
      return std::make_unique<RawRetrievalConditioning>(m, n_action_queries);
    case MemoryConsumer::kWeaverRaw:
      return std::make_unique<WovenRawUnits>(m, n_action_queries);
    case MemoryConsumer::kWeaver:
      break;
  }
  return std::make_unique<WovenMemory>(m, n_action_queries);
}

}  // namespace lamem

// FastDdsParticipant: lamem's transport::Participant on Fast DDS 2.9.
// Thread-safety: CreateRawWriter/Reader may be called from any thread; see
// fastdds_endpoints.h for the endpoints and fastdds_core.h for ownership.
#include <memory>

#include "common/transport/fastdds/fastdds_core.h"
#include "common/transport/fastdds/fastdds_endpoints.h"
#include "common/transport/fastdds/fastdds_types.h"
#include "common/transport/transport.h"

namespace lamem::transport {
namespace {

class FastDdsParticipant final : public Participant {
 public:
  explicit FastDdsParticipant(const Options& o) : Participant(o), core_(std::make_shared<fastdds::Core>(o)) {}

 protected:
  std::unique_ptr<RawWriter> CreateRawWriter(MsgKind kind, const std::string& topic, Qos qos) override {
    return fastdds::DispatchKind(kind, [&](auto k) -> std::unique_ptr<RawWriter> {
      return std::make_unique<fastdds::FastWriter<decltype(k)>>(core_, kind, topic, qos);
    });
  }

  std::unique_ptr<RawReader> CreateRawReader(MsgKind kind, const std::string& topic, Qos qos,
                                             RawCallback cb) override {
    RawCallback guarded = [cb = std::move(cb), topic](void* m) { InvokeGuarded(cb, m, topic); };
    return fastdds::DispatchKind(kind, [&](auto k) -> std::unique_ptr<RawReader> {
      return std::make_unique<fastdds::FastReader<decltype(k)>>(core_, kind, topic, qos, guarded);
    });
  }

 private:
  std::shared_ptr<fastdds::Core> core_;
};

}  // namespace

std::unique_ptr<Participant> CreateFastDdsParticipant(const Options& options) {
  return std::make_unique<FastDdsParticipant>(options);
}

}  // namespace lamem::transport

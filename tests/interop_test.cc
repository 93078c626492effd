// Cross-process conformance of the transport: every message type out to a
// real `lamem-echo` child process on the other vendor and back. In one
// process, every vendor and vendor pair runs the conformance suite
// (common/transport/test/conformance_test.cc).
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "common/transport/message_types.h"
#include "common/transport/transport.h"
#include "tests/support/collector.h"
#include "common/subprocess.h"
#include "tests/support/samples.h"
#include "tests/support/test_domain.h"

namespace lamem {
namespace {

using namespace std::chrono_literals;
using transport::Participant;
using transport::Qos;
using transport::Vendor;
using testing::Collector;
using testing::MakeSample;

std::unique_ptr<Participant> Make(Vendor v, std::vector<std::string> partitions = {}) {
  transport::Options o;
  o.vendor = v;
  o.domain_id = testing::ClaimTestDomain();
  o.loopback_only = true;
  o.partitions = std::move(partitions);
  o.participant_name = std::string("interop-") + transport::VendorName(v);
  return Participant::Create(o);
}

// Sends `sample` until the reader has a sample equal to it. Resending covers
// the documented loss of the first samples right after matching; equality is
// checked on every field, payload bytes included.
template <class T>
::testing::AssertionResult Deliver(transport::Writer<T>& w, Collector<T>& c, const T& sample,
                                   std::chrono::milliseconds timeout = 15s) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!w.Write(sample)) return ::testing::AssertionFailure() << "Write failed";
    if (c.WaitFor([&](const T& m) { return m == sample; }, 1s)) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no identical sample within timeout; got " << c.Size() << " samples";
}

struct Pairing {
  Vendor writer;
  Vendor reader;
};
std::string Name(const ::testing::TestParamInfo<Pairing>& p) {
  return std::string(transport::VendorName(p.param.writer)) + "_to_" + transport::VendorName(p.param.reader);
}

// Two processes: this test on vendor `writer`, a lamem-echo child on vendor
// `reader`, every type out and back (so each direction crosses a process).
class CrossProcess : public ::testing::TestWithParam<Pairing> {};

TEST_P(CrossProcess, EchoEveryType) {
  const uint32_t domain = testing::ClaimTestDomain();
  const std::string dir = MakeTempDir("lamem-interop");
  ChildProcess echo({"lamem-echo", "--vendor", transport::VendorName(GetParam().reader), "--domain",
                              std::to_string(domain), "--in", "lamem/test/cp/in", "--out", "lamem/test/cp/out",
                              "--stdin-exit"},
                             dir + "/echo.log");
  ASSERT_TRUE(echo.WaitForLine("READY", 20s)) << echo.ReadLog();
  auto p = Make(GetParam().writer);
  int n = 0;
  transport::ForEachMessageType([&](auto tag) {
    using T = typename decltype(tag)::type;
    const std::string name = transport::ShortTypeName(transport::KindOf<T>::value);
    Collector<T> back;
    auto r = p->CreateReader<T>("lamem/test/cp/out/" + name, Qos::kStream, back.Callback());
    auto w = p->CreateWriter<T>("lamem/test/cp/in/" + name, Qos::kStream);
    ASSERT_TRUE(w->WaitForReaders(1, 10s)) << name;
    ASSERT_TRUE(r->WaitForWriters(1, 10s)) << name;
    for (size_t bytes : {size_t{0}, size_t{256} << 10, size_t{8} << 20}) {
      EXPECT_TRUE(Deliver(*w, back, MakeSample<T>(500 + n++, bytes))) << name << " payload " << bytes;
    }
  });
  EXPECT_TRUE(echo.Running()) << echo.ReadLog();
}

INSTANTIATE_TEST_SUITE_P(Pairs, CrossProcess,
                         ::testing::Values(Pairing{Vendor::kFastDds, Vendor::kFastDds},
                                           Pairing{Vendor::kCyclone, Vendor::kCyclone},
                                           Pairing{Vendor::kFastDds, Vendor::kCyclone},
                                           Pairing{Vendor::kCyclone, Vendor::kFastDds}),
                         Name);

}  // namespace
}  // namespace lamem

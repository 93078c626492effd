// Test isolation: every test process claims a DDS domain id of its own.
//
// ClaimTestDomain() takes an exclusive flock on /tmp/lamem-test-domains/<id>
// for the first free id in [kFirst, kLast] and holds it until the process
// exits, so any number of test binaries (and parallel ctest or CI runs on one
// host) never share a domain. Runs that share a loopback but not /tmp (CI
// containers) cannot see each other's locks; they start the search at a
// random id, so they rarely meet, and a test that reads whatever sample comes
// first also uses a partition of its own. Child processes a test starts are
// given the id explicitly. Thread-safe; the claim is made once per process.
#pragma once

#include <cstdint>

namespace lamem::testing {

inline constexpr uint32_t kFirstTestDomain = 100;
inline constexpr uint32_t kLastTestDomain = 230;

uint32_t ClaimTestDomain();

}  // namespace lamem::testing

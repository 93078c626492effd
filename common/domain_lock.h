// ClaimFreeDomain(): picks a DDS domain id no other lamem-launch or lamem-eval on this host
// holds, so two launches (or a launch and a test run) never cross-talk.
//
// It takes an exclusive flock on <dir>/<id> for the first free id in
// [first, last]; the lock lives as long as the process (the fd is never
// closed), so a crashed launcher frees its domain automatically. The tests
// claim ids 100-230 in /tmp/lamem-test-domains; the launcher uses 1-99 in
// /tmp/lamem-domains. Not thread-safe; call once per process.
#pragma once

#include <cstdint>
#include <string>

namespace lamem {

// Returns the claimed id, or -1 (with *error set) when every id is taken or
// the lock directory cannot be used.
int ClaimFreeDomain(const std::string& dir, uint32_t first, uint32_t last, std::string* error);

}  // namespace lamem

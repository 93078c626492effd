// Fast DDS's intraprocess shortcut, for transport tests only: switched off
// at start-up in every test binary that links this, so samples between two
// participants of one process really cross the UDP (or SHM) transport.
#pragma once

namespace lamem::testing {

void SetFastDdsIntraprocess(bool on);

}  // namespace lamem::testing

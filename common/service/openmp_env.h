// EnsurePassiveOpenMP: re-executes the process with OMP_WAIT_POLICY=passive
// unless the variable is already set.
//
// Why: lamem runs several OpenMP processes (the four services, a robot, a
// benchmark) on few cores. With libgomp's default spinning barriers an idle
// process's threads steal the cores the busy one needs, making 2-thread runs
// up to 10x slower (docs/PERFORMANCE.md). libgomp reads the variable when it
// is loaded, before main(), so setting it must happen before exec. Call it
// first thing in main(); a user's explicit OMP_WAIT_POLICY is respected.
#pragma once

namespace lamem::service {

void EnsurePassiveOpenMP(char** argv);

}  // namespace lamem::service

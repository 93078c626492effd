// Keeps large heap blocks resident so multi-MB tensor buffers are reused
// instead of being mmap'ed fresh (and page-faulted in) for every sample.
//
// Why: every received sample allocates a few payload-sized buffers (Cyclone's
// reassembled serdata, the deserialised sample, the msg copy). glibc serves
// blocks above its mmap threshold with fresh mmaps and trims freed heap tops,
// so each 1 MB buffer costs ~256 page faults; on this project's VMs that made
// a cross-process 1 MB round trip ~20x slower (measured p50: ~23 ms vs
// ~1 ms, loopback UDP, Cyclone 0.10.2).
//
// KeepLargeBuffersResident() raises glibc's mmap threshold to its maximum
// (32 MiB) and the trim threshold to 512 MiB, once per process. The cost is
// that freed memory up to the process's peak stays mapped. It does nothing
// when the user tuned malloc through GLIBC_TUNABLES or MALLOC_*_ variables,
// or when the C library is not glibc. Thread-safe (std::call_once).
#pragma once

namespace lamem::transport::cyclone {

void KeepLargeBuffersResident();

}  // namespace lamem::transport::cyclone

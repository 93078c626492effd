// CRC32C (Castagnoli, polynomial 0x1EDC6F41, reflected 0x82F63B78): the
// checksum the vault store keeps with every stored record, as LevelDB and
// RocksDB keep one with every block. With SSE4.2 (the build's -march=native
// on x86-64) the CPU's crc32 instruction, 8 bytes per step; otherwise
// table-driven, one byte per step (~10x slower; lamem-bench-store measures it).
// Test vectors: RFC 3720 (iSCSI) B.4. Stateless and thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace lamem {

// Continues a CRC: Crc32c(b, Crc32c(a)) == Crc32c(a + b). Start with crc = 0.
uint32_t Crc32c(const void* data, size_t n, uint32_t crc = 0);
inline uint32_t Crc32c(std::string_view s, uint32_t crc = 0) { return Crc32c(s.data(), s.size(), crc); }
// The table-driven version, always available (tests compare both).
uint32_t Crc32cPortable(const void* data, size_t n, uint32_t crc = 0);

}  // namespace lamem

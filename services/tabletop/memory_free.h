// The memory-free variant of a checkpoint (the paper's "w/o dual memory"
// ablation): a directory whose config.json is the original's with
// memory.use_short = memory.use_long = false (the reasoner then neither
// waits for nor weaves MemoryTokens) and whose other files are symlinks to
// the original's. Thread-safe (filesystem only).
#pragma once

#include <string>

#include "common/status.h"

namespace lamem::tabletop {

Status MakeMemoryFreeCheckpoint(const std::string& src_dir, const std::string& dst_dir);

}  // namespace lamem::tabletop

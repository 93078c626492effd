// lamem::weights::SafeTensors: read-only, mmap-backed safetensors file
// (8-byte little-endian header length, JSON header, raw tensor bytes).
//
// Open() validates the whole header up front (every entry's dtype, shape,
// offsets and size, offsets inside the file), so a truncated file, a bad
// header or a mis-sized tensor is reported as a Status naming the file and
// tensor instead of a crash later. Reads convert F32/F16/BF16 to float32 and
// reject non-finite values (a corrupt tensor) naming the tensor.
// Thread-safe for concurrent reads after Open (the mapping is immutable).
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/nn/mat.h"
#include "common/nn/status.h"

namespace lamem::weights {

enum class StDType { kF32, kF16, kBF16 };

struct TensorEntry {
  StDType dtype;
  std::vector<int64_t> shape;
  size_t offset = 0;  // bytes from the start of the data section
  size_t nbytes = 0;
  size_t NumElements() const;
};

class SafeTensors {
 public:
  ~SafeTensors();
  SafeTensors(const SafeTensors&) = delete;
  SafeTensors& operator=(const SafeTensors&) = delete;

  static nn::Status Open(const std::string& path, std::unique_ptr<SafeTensors>* out);

  const std::string& path() const { return path_; }
  bool Has(const std::string& name) const { return entries_.count(name) != 0; }
  const TensorEntry* Find(const std::string& name) const;
  std::vector<std::string> Names() const;
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

  // Converts tensor `name` to float32 into out[0..numel). Fails (naming the
  // tensor) when it is missing, its shape differs from `shape`, or it holds
  // NaN/Inf.
  nn::Status ReadF32(const std::string& name, const std::vector<int64_t>& shape, float* out) const;
  // Reads a tensor of exactly `shape` into out, resized to
  // [shape[0], prod(shape[1:])] (a 1-D tensor becomes [1, n]).
  nn::Status ReadMat(const std::string& name, const std::vector<int64_t>& shape, nn::Mat* out) const;

 private:
  SafeTensors() = default;
  std::string path_;
  void* map_ = nullptr;
  size_t map_size_ = 0;
  const uint8_t* data_ = nullptr;  // start of the data section
  std::map<std::string, TensorEntry> entries_;
  std::map<std::string, std::string> metadata_;
};

// A named float32 tensor for WriteSafeTensors.
struct NamedTensor {
  std::string name;
  std::vector<int64_t> shape;
  std::vector<float> values;
};

// Writes tensors to `path` in safetensors format as `dtype` (tests and tools;
// the training scripts have their own Python writer).
nn::Status WriteSafeTensors(const std::string& path, const std::vector<NamedTensor>& tensors,
                            StDType dtype = StDType::kF32,
                            const std::map<std::string, std::string>& metadata = {});

std::string ShapeToString(const std::vector<int64_t>& shape);

}  // namespace lamem::weights

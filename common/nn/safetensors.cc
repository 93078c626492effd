#include "common/nn/safetensors.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "common/tensor.h"

namespace lamem::weights {
namespace {

using nn::Status;
using nn::CorruptDataError;
using nn::InvalidArgumentError;
using nn::InternalError;
using nn::NotFoundError;

// Headers beyond this are not plausible (a 7B checkpoint's header is ~100 KB).
constexpr uint64_t kMaxHeaderBytes = 100ull << 20;

size_t ItemBytes(StDType t) { return t == StDType::kF32 ? 4 : 2; }

bool ParseDType(const std::string& s, StDType* t) {
  if (s == "F32") { *t = StDType::kF32; return true; }
  if (s == "F16") { *t = StDType::kF16; return true; }
  if (s == "BF16") { *t = StDType::kBF16; return true; }
  return false;
}

const char* DTypeString(StDType t) {
  switch (t) {
    case StDType::kF32: return "F32";
    case StDType::kF16: return "F16";
    case StDType::kBF16: return "BF16";
  }
  return "?";
}

}  // namespace

size_t TensorEntry::NumElements() const {
  size_t n = 1;
  for (int64_t d : shape) n *= static_cast<size_t>(d);
  return n;
}

std::string ShapeToString(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? "," : "") + std::to_string(shape[i]);
  return s + "]";
}

SafeTensors::~SafeTensors() {
  if (map_) munmap(map_, map_size_);
}

Status SafeTensors::Open(const std::string& path, std::unique_ptr<SafeTensors>* out) {
  std::unique_ptr<SafeTensors> st(new SafeTensors());
  st->path_ = path;
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return NotFoundError("cannot open " + path + ": " + std::strerror(errno));
  struct stat sb;
  if (fstat(fd, &sb) != 0) {
    ::close(fd);
    return NotFoundError("cannot stat " + path);
  }
  size_t fsize = static_cast<size_t>(sb.st_size);
  if (fsize < 8) {
    ::close(fd);
    return CorruptDataError(path + ": truncated (" + std::to_string(fsize) + " bytes, no header length)");
  }
  void* m = mmap(nullptr, fsize, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (m == MAP_FAILED) return InternalError("mmap failed for " + path);
  st->map_ = m;
  st->map_size_ = fsize;
  const uint8_t* base = static_cast<const uint8_t*>(m);
  uint64_t hlen = 0;
  for (int i = 0; i < 8; ++i) hlen |= static_cast<uint64_t>(base[i]) << (8 * i);
  if (hlen > kMaxHeaderBytes || hlen > fsize - 8)
    return CorruptDataError(path + ": bad header length " + std::to_string(hlen) + " for a file of " +
                            std::to_string(fsize) + " bytes (truncated or not safetensors)");
  const char* hbeg = reinterpret_cast<const char*>(base + 8);
  nlohmann::json header = nlohmann::json::parse(hbeg, hbeg + hlen, nullptr, /*allow_exceptions=*/false);
  if (header.is_discarded() || !header.is_object())
    return CorruptDataError(path + ": header is not a JSON object");
  st->data_ = base + 8 + hlen;
  const size_t data_size = fsize - 8 - hlen;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const auto& v = it.value();
    if (name == "__metadata__") {
      if (v.is_object())
        for (auto m2 = v.begin(); m2 != v.end(); ++m2)
          if (m2.value().is_string()) st->metadata_[m2.key()] = m2.value().get<std::string>();
      continue;
    }
    const std::string where = path + ": tensor '" + name + "'";
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") || !v.contains("data_offsets"))
      return CorruptDataError(where + ": header entry lacks dtype/shape/data_offsets");
    TensorEntry e;
    if (!v["dtype"].is_string() || !ParseDType(v["dtype"].get<std::string>(), &e.dtype))
      return CorruptDataError(where + ": unsupported dtype " + v["dtype"].dump() + " (want F32, F16 or BF16)");
    if (!v["shape"].is_array()) return CorruptDataError(where + ": shape is not an array");
    size_t numel = 1;
    for (const auto& d : v["shape"]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0 || d.get<int64_t>() > (int64_t{1} << 40))
        return CorruptDataError(where + ": bad dimension " + d.dump());
      int64_t di = d.get<int64_t>();
      e.shape.push_back(di);
      if (di != 0 && numel > std::numeric_limits<size_t>::max() / static_cast<size_t>(di))
        return CorruptDataError(where + ": shape overflows");
      numel *= static_cast<size_t>(di);
    }
    const auto& off = v["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      return CorruptDataError(where + ": bad data_offsets " + off.dump());
    uint64_t b = off[0].get<uint64_t>(), en = off[1].get<uint64_t>();
    if (b > en || en > data_size)
      return CorruptDataError(where + ": data_offsets [" + std::to_string(b) + "," + std::to_string(en) +
                              "] outside the " + std::to_string(data_size) + "-byte data section (truncated file?)");
    if (numel > std::numeric_limits<size_t>::max() / 4 || en - b != numel * ItemBytes(e.dtype))
      return CorruptDataError(where + ": " + std::to_string(en - b) + " bytes do not match shape " +
                              ShapeToString(e.shape) + " of " + DTypeString(e.dtype));
    e.offset = b;
    e.nbytes = en - b;
    st->entries_.emplace(name, std::move(e));
  }
  *out = std::move(st);
  return Status::Ok();
}

const TensorEntry* SafeTensors::Find(const std::string& name) const {
  auto it = entries_.find(name);
  return it == entries_.end() ? nullptr : &it->second;
}

std::vector<std::string> SafeTensors::Names() const {
  std::vector<std::string> n;
  for (const auto& kv : entries_) n.push_back(kv.first);
  return n;
}

Status SafeTensors::ReadF32(const std::string& name, const std::vector<int64_t>& shape, float* out) const {
  const TensorEntry* e = Find(name);
  if (!e) return NotFoundError(path_ + ": missing tensor '" + name + "' (expected shape " + ShapeToString(shape) + ")");
  if (e->shape != shape)
    return InvalidArgumentError(path_ + ": tensor '" + name + "' has shape " + ShapeToString(e->shape) +
                                   ", expected " + ShapeToString(shape));
  const uint8_t* p = data_ + e->offset;
  const size_t n = e->NumElements();
  for (size_t i = 0; i < n; ++i) {
    float f;
    if (e->dtype == StDType::kF32) {
      std::memcpy(&f, p + 4 * i, 4);
    } else {
      uint16_t h;
      std::memcpy(&h, p + 2 * i, 2);
      f = e->dtype == StDType::kF16 ? HalfToFloat(h) : BFloat16ToFloat(h);
    }
    if (!std::isfinite(f))
      return CorruptDataError(path_ + ": tensor '" + name + "' holds a non-finite value at element " + std::to_string(i));
    out[i] = f;
  }
  return Status::Ok();
}

Status SafeTensors::ReadMat(const std::string& name, const std::vector<int64_t>& shape, nn::Mat* out) const {
  if (shape.empty()) return InvalidArgumentError("ReadMat: empty shape for " + name);
  int64_t rows = shape.size() == 1 ? 1 : shape[0];
  int64_t cols = 1;
  for (size_t i = shape.size() == 1 ? 0 : 1; i < shape.size(); ++i) cols *= shape[i];
  if (rows > std::numeric_limits<int>::max() || cols > std::numeric_limits<int>::max())
    return InvalidArgumentError("ReadMat: tensor too large: " + name);
  out->Resize(static_cast<int>(rows), static_cast<int>(cols));
  return ReadF32(name, shape, out->data());
}

Status WriteSafeTensors(const std::string& path, const std::vector<NamedTensor>& tensors, StDType dtype,
                        const std::map<std::string, std::string>& metadata) {
  nlohmann::json header = nlohmann::json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  size_t off = 0;
  for (const auto& t : tensors) {
    size_t numel = 1;
    for (int64_t d : t.shape) numel *= static_cast<size_t>(d);
    if (numel != t.values.size())
      return InvalidArgumentError("WriteSafeTensors: '" + t.name + "' has " + std::to_string(t.values.size()) +
                                     " values for shape " + ShapeToString(t.shape));
    size_t nb = numel * ItemBytes(dtype);
    header[t.name] = {{"dtype", DTypeString(dtype)}, {"shape", t.shape}, {"data_offsets", {off, off + nb}}};
    off += nb;
  }
  std::string hs = header.dump();
  while ((hs.size() + 8) % 8) hs.push_back(' ');  // align the data section
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return NotFoundError("cannot write " + path);
  uint64_t hl = hs.size();
  for (int i = 0; i < 8; ++i) f.put(static_cast<char>((hl >> (8 * i)) & 0xff));
  f.write(hs.data(), static_cast<std::streamsize>(hs.size()));
  for (const auto& t : tensors) {
    if (dtype == StDType::kF32) {
      f.write(reinterpret_cast<const char*>(t.values.data()), static_cast<std::streamsize>(t.values.size() * 4));
    } else {
      for (float v : t.values) {
        uint16_t h = dtype == StDType::kF16 ? FloatToHalf(v) : FloatToBFloat16(v);
        f.write(reinterpret_cast<const char*>(&h), 2);
      }
    }
  }
  if (!f) return NotFoundError("write failed for " + path);
  return Status::Ok();
}

}  // namespace lamem::weights

#include "common/transport/cyclone/cyclone_convert.h"

#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "common/message_fields.h"

namespace lamem::transport::cyclone {
namespace {

// msg::VaultUnitInfo and its wire struct are both five 4-byte fields in IDL
// order, so a vector of one is borrowed as a sequence of the other.
static_assert(std::is_standard_layout_v<msg::VaultUnitInfo>);
static_assert(sizeof(msg::VaultUnitInfo) == sizeof(lamem_wire_VaultUnitInfo));
static_assert(offsetof(msg::VaultUnitInfo, unit_id) == offsetof(lamem_wire_VaultUnitInfo, unit_id));
static_assert(offsetof(msg::VaultUnitInfo, first_step) == offsetof(lamem_wire_VaultUnitInfo, first_step));
static_assert(offsetof(msg::VaultUnitInfo, last_step) == offsetof(lamem_wire_VaultUnitInfo, last_step));
static_assert(offsetof(msg::VaultUnitInfo, merged_count) == offsetof(lamem_wire_VaultUnitInfo, merged_count));
static_assert(offsetof(msg::VaultUnitInfo, next_key_cosine) == offsetof(lamem_wire_VaultUnitInfo, next_key_cosine));

// Points a dds sequence at a vector's storage. The serializer only reads it;
// _release = false tells Cyclone it does not own the buffer.
template <class Seq, class T>
void Borrow(const std::vector<T>& v, Seq* s) {
  using Elem = std::remove_pointer_t<decltype(s->_buffer)>;
  static_assert(sizeof(Elem) == sizeof(T));
  if (v.size() > std::numeric_limits<uint32_t>::max())
    throw std::length_error("sequence of " + std::to_string(v.size()) + " elements exceeds the IDL limit of 2^32-1");
  s->_maximum = s->_length = static_cast<uint32_t>(v.size());
  s->_buffer = reinterpret_cast<Elem*>(const_cast<T*>(v.data()));
  s->_release = false;
}

char* Borrow(const std::string& s) { return const_cast<char*>(s.c_str()); }

template <class T, class Seq>
void Copy(const Seq& s, std::vector<T>* v) {
  static_assert(sizeof(*s._buffer) == sizeof(T));
  if (s._length == 0 || s._buffer == nullptr) {
    v->clear();
    return;
  }
  const T* first = reinterpret_cast<const T*>(s._buffer);
  v->assign(first, first + s._length);
}

std::string Copy(const char* s) { return s ? std::string(s) : std::string(); }

void TensorToWire(const Tensor& t, lamem_wire_Tensor* w) {
  w->dtype = static_cast<uint8_t>(t.dtype);
  Borrow(t.shape, &w->shape);
  Borrow(t.data, &w->data);
}

// The dtype code is kept as received: receivers validate it (IsKnownDType)
// together with the shape/size consistency, so a bad sender is reported there.
void TensorFromWire(const lamem_wire_Tensor& w, Tensor* t) {
  t->dtype = static_cast<DType>(w.dtype);
  Copy(w.shape, &t->shape);
  Copy(w.data, &t->data);
}

// One overload per kind of field, for the three expansions below:
// Put borrows (ToWire), Get copies (FromWire), Bound sizes (SerializedSizeBound).
template <class T>
void Put(const T& m, T* w) { *w = m; }  // scalars and codes, kept raw: receivers validate them
void Put(const std::string& m, char** w) { *w = Borrow(m); }
template <class T, class Seq>
void Put(const std::vector<T>& m, Seq* w) { Borrow(m, w); }  // VaultUnitInfo too: same layout (asserted above)
void Put(const Tensor& m, lamem_wire_Tensor* w) { TensorToWire(m, w); }
void Put(const msg::RetrievalTrace& m, lamem_wire_RetrievalTrace* w);

template <class T>
void Get(const T& w, T* m) { *m = w; }
void Get(const char* w, std::string* m) { *m = Copy(w); }
template <class Seq, class T>
void Get(const Seq& w, std::vector<T>* m) { Copy(w, m); }
void Get(const lamem_wire_Tensor& w, Tensor* m) { TensorFromWire(w, m); }
void Get(const lamem_wire_RetrievalTrace& w, msg::RetrievalTrace* m);

// Fixed-size fields take at most 8 bytes each with alignment padding; the
// encapsulation header and the struct's padding fit in kHeader.
constexpr size_t kHeader = 64;
template <class T>
size_t Bound(const T&) { return 8; }
template <class T>
size_t Bound(const std::vector<T>& v) { return 8 + v.size() * sizeof(T); }  // length + padding + elements
size_t Bound(const std::string& s) { return 8 + s.size() + 1; }
size_t Bound(const Tensor& t) { return 8 + Bound(t.shape) + Bound(t.data); }
size_t Bound(const msg::RetrievalTrace& m);

#define LAMEM_PUT(f) Put(m.f, &w->f);
#define LAMEM_GET(f) Get(w.f, &m->f);
#define LAMEM_BOUND(f) +Bound(m.f)

void Put(const msg::RetrievalTrace& m, lamem_wire_RetrievalTrace* w) { LAMEM_FIELDS_RetrievalTrace(LAMEM_PUT) }
void Get(const lamem_wire_RetrievalTrace& w, msg::RetrievalTrace* m) { LAMEM_FIELDS_RetrievalTrace(LAMEM_GET) }
size_t Bound(const msg::RetrievalTrace& m) { return 0 LAMEM_FIELDS_RetrievalTrace(LAMEM_BOUND); }

}  // namespace

#define LAMEM_CONVERT(T)                                                                            \
  void ToWire(const msg::T& m, lamem_wire_##T* w) { LAMEM_FIELDS_##T(LAMEM_PUT) }                   \
  void FromWire(const lamem_wire_##T& w, msg::T* m) { LAMEM_FIELDS_##T(LAMEM_GET) }                 \
  size_t SerializedSizeBound(const msg::T& m) { return kHeader LAMEM_FIELDS_##T(LAMEM_BOUND); }
LAMEM_TOPIC_MESSAGES(LAMEM_CONVERT)
#undef LAMEM_CONVERT
#undef LAMEM_BOUND
#undef LAMEM_GET
#undef LAMEM_PUT

}  // namespace lamem::transport::cyclone

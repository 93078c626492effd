#include "common/transport/fastdds/fastdds_convert.h"

#include <utility>
#include <vector>

#include "common/message_fields.h"

namespace lamem::transport::fastdds {

// The dtype travels as its raw code: an unknown code survives the trip and is
// rejected by the receiver's validation, not silently remapped here.
void ToWire(const Tensor& m, wire::Tensor* w) {
  w->dtype(static_cast<uint8_t>(m.dtype));
  w->shape(m.shape);
  w->data(m.data);
}
void FromWire(wire::Tensor&& w, Tensor* m) {
  m->dtype = static_cast<DType>(w.dtype());
  m->shape = std::move(w.shape());
  m->data = std::move(w.data());
}

namespace {

// One overload pair per kind of field; fastddsgen gives every member a
// reference accessor, so each field is Put(m.f, &w->f()) / Get(w.f(), &m->f).
template <class T>
void Put(const T& m, T* w) { *w = m; }  // scalars, strings, sequences of scalars
void Put(const Tensor& m, wire::Tensor* w) { ToWire(m, w); }
void Put(const msg::RetrievalTrace& m, wire::RetrievalTrace* w) { ToWire(m, w); }
void Put(const std::vector<msg::VaultUnitInfo>& m, std::vector<wire::VaultUnitInfo>* w) {
  w->resize(m.size());
  for (size_t i = 0; i < m.size(); ++i) ToWire(m[i], &(*w)[i]);
}

template <class T>
void Get(T& w, T* m) { *m = std::move(w); }  // the payload moves out of the received sample
void Get(wire::Tensor& w, Tensor* m) { FromWire(std::move(w), m); }
void Get(wire::RetrievalTrace& w, msg::RetrievalTrace* m) { FromWire(std::move(w), m); }
void Get(std::vector<wire::VaultUnitInfo>& w, std::vector<msg::VaultUnitInfo>* m) {
  m->resize(w.size());
  for (size_t i = 0; i < w.size(); ++i) FromWire(std::move(w[i]), &(*m)[i]);
}

}  // namespace

// Codes (image_format, representation, command, code) travel raw, like dtype:
// an unknown one is the receiver's to reject.
#define LAMEM_PUT(f) Put(m.f, &w->f());
#define LAMEM_GET(f) Get(w.f(), &m->f);
#define LAMEM_CONVERT(T)                                                                 \
  void ToWire(const msg::T& m, wire::T* w) { LAMEM_FIELDS_##T(LAMEM_PUT) }               \
  void FromWire(wire::T&& w, msg::T* m) { LAMEM_FIELDS_##T(LAMEM_GET) }
LAMEM_WIRE_MESSAGES(LAMEM_CONVERT)
#undef LAMEM_CONVERT
#undef LAMEM_GET
#undef LAMEM_PUT

}  // namespace lamem::transport::fastdds

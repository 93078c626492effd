#include "common/messages.h"

#include "common/message_fields.h"

namespace lamem::msg {

bool IsKnownActionRepresentation(uint8_t code) {
  return code == static_cast<uint8_t>(ActionRepresentation::kDelta) ||
         code == static_cast<uint8_t>(ActionRepresentation::kAbsolute);
}

// Field by field over message_fields.h's lists, so a new field is compared
// without an edit here.
#define LAMEM_EQ_FIELD(f) &&a.f == b.f
#define LAMEM_EQ(T) \
  bool operator==(const T& a, const T& b) { return true LAMEM_FIELDS_##T(LAMEM_EQ_FIELD); }
LAMEM_WIRE_MESSAGES(LAMEM_EQ)
#undef LAMEM_EQ
#undef LAMEM_EQ_FIELD

}  // namespace lamem::msg

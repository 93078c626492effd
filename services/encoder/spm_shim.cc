// liblamem_spm.so: a C interface to SentencePiece, loaded with dlopen().
//
// Why a separate shared object: Debian's libsentencepiece bundles its own
// copy of protobuf-lite and exports it. Linked into a process that also uses
// the system libprotobuf (the memory service's vault store, the in-process
// policy), the two copies interpose each other's symbols and the process
// crashes during static initialisation. Loading this shim with RTLD_LOCAL |
// RTLD_DEEPBIND (spm.cc) keeps SentencePiece bound to its own copy.
#include <sentencepiece_processor.h>

#include <cstring>
#include <string>
#include <vector>

namespace {
void CopyError(const std::string& s, char* err, size_t n) {
  if (!err || n == 0) return;
  std::strncpy(err, s.c_str(), n - 1);
  err[n - 1] = '\0';
}
}  // namespace

extern "C" {

void* lamem_spm_load(const char* path, char* err, size_t errlen) {
  auto* sp = new sentencepiece::SentencePieceProcessor();
  auto st = sp->Load(path);
  if (!st.ok()) {
    CopyError(st.ToString(), err, errlen);
    delete sp;
    return nullptr;
  }
  return sp;
}

void lamem_spm_free(void* h) { delete static_cast<sentencepiece::SentencePieceProcessor*>(h); }

// Writes up to `cap` ids; returns how many the text has (may exceed cap), or -1.
int lamem_spm_encode(void* h, const char* text, size_t len, int* out, int cap, char* err, size_t errlen) {
  std::vector<int> ids;
  auto st = static_cast<sentencepiece::SentencePieceProcessor*>(h)->Encode(std::string(text, len), &ids);
  if (!st.ok()) {
    CopyError(st.ToString(), err, errlen);
    return -1;
  }
  for (int i = 0; i < static_cast<int>(ids.size()) && i < cap; ++i) out[i] = ids[i];
  return static_cast<int>(ids.size());
}

int lamem_spm_bos(void* h) { return static_cast<sentencepiece::SentencePieceProcessor*>(h)->bos_id(); }
int lamem_spm_vocab(void* h) { return static_cast<sentencepiece::SentencePieceProcessor*>(h)->GetPieceSize(); }

}  // extern "C"

// SentencePiece: the tokenizer behind PromptTokenizer, reached through
// liblamem_spm.so (see spm_shim.cc for why it is loaded with dlopen).
// The shim is looked up in $LAMEM_SPM_LIB, then next to the running
// executable, then ../lib relative to it. Thread-safe after Load (Encode is
// const, as SentencePieceProcessor::Encode is).
#pragma once

#include <string>
#include <vector>

#include "common/status.h"

namespace lamem::encoder {

class SentencePiece {
 public:
  SentencePiece() = default;
  ~SentencePiece();
  SentencePiece(const SentencePiece&) = delete;
  SentencePiece& operator=(const SentencePiece&) = delete;

  Status Load(const std::string& model_path);
  Status Encode(const std::string& text, std::vector<int>* ids) const;
  int bos_id() const;
  int vocab_size() const;
  bool loaded() const { return handle_ != nullptr; }

 private:
  struct Api;
  const Api* api_ = nullptr;
  void* handle_ = nullptr;
};

}  // namespace lamem::encoder

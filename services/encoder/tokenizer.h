// lamem::encoder::PromptTokenizer: SentencePiece over the OpenVLA/CogACT
// prompt "In: What action should the robot take to {instruction}?\nOut:"
// (instruction ASCII-lower-cased, BOS first). Rejects, with a Status:
// empty or over-long instructions, invalid UTF-8, control bytes, and prompts
// longer than llm.max_instruction_tokens (BOS included).
// Load once; Encode is const and thread-safe (SentencePieceProcessor::Encode is).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/nn/status.h"
#include "services/encoder/spm.h"

namespace lamem::encoder {

class PromptTokenizer {
 public:
  static constexpr size_t kMaxInstructionBytes = 1024;

  PromptTokenizer();
  ~PromptTokenizer();
  nn::Status Load(const std::string& model_path, int max_tokens);
  // ids = [BOS, pieces of the prompt...].
  nn::Status Encode(const std::string& instruction, std::vector<int>* ids) const;
  static std::string BuildPrompt(const std::string& instruction);  // after validation
  int vocab_size() const;
  int bos_id() const;

 private:
  SentencePiece sp_;
  int max_tokens_ = 0;
};

// True when s is valid UTF-8 (no overlongs, surrogates or code points > U+10FFFF).
bool IsValidUtf8(const std::string& s);

}  // namespace lamem::encoder

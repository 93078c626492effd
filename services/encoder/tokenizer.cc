#include "services/encoder/tokenizer.h"


namespace lamem::encoder {

bool IsValidUtf8(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  size_t i = 0, n = s.size();
  while (i < n) {
    unsigned c = p[i];
    int len;
    unsigned cp;
    if (c < 0x80) { ++i; continue; }
    if ((c & 0xE0) == 0xC0) { len = 2; cp = c & 0x1F; }
    else if ((c & 0xF0) == 0xE0) { len = 3; cp = c & 0x0F; }
    else if ((c & 0xF8) == 0xF0) { len = 4; cp = c & 0x07; }
    else return false;
    if (i + len > n) return false;
    for (int k = 1; k < len; ++k) {
      if ((p[i + k] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (p[i + k] & 0x3F);
    }
    if ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000)) return false;
    if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

PromptTokenizer::PromptTokenizer() = default;
PromptTokenizer::~PromptTokenizer() = default;

nn::Status PromptTokenizer::Load(const std::string& path, int max_tokens) {
  LAMEM_RETURN_IF_ERROR(sp_.Load(path));
  if (sp_.bos_id() < 0) return nn::CorruptDataError("tokenizer " + path + " has no BOS piece");
  max_tokens_ = max_tokens;
  return nn::Status::Ok();
}

std::string PromptTokenizer::BuildPrompt(const std::string& instruction) {
  std::string lower = instruction;
  for (char& ch : lower)
    if (ch >= 'A' && ch <= 'Z') ch = static_cast<char>(ch - 'A' + 'a');
  return "In: What action should the robot take to " + lower + "?\nOut:";
}

nn::Status PromptTokenizer::Encode(const std::string& instruction, std::vector<int>* ids) const {
  if (!sp_.loaded()) return nn::InternalError("tokenizer not loaded");
  if (instruction.empty()) return nn::InvalidArgumentError("instruction is empty");
  if (instruction.size() > kMaxInstructionBytes)
    return nn::OutOfRangeError("instruction is " + std::to_string(instruction.size()) + " bytes, limit " +
                               std::to_string(kMaxInstructionBytes));
  if (!IsValidUtf8(instruction)) return nn::InvalidArgumentError("instruction is not valid UTF-8");
  for (unsigned char ch : instruction)
    if (ch < 0x20 || ch == 0x7F)
      return nn::InvalidArgumentError("instruction contains control byte 0x" +
                                      std::string(1, "0123456789abcdef"[ch >> 4]) +
                                      std::string(1, "0123456789abcdef"[ch & 15]));
  std::vector<int> pieces;
  LAMEM_RETURN_IF_ERROR(sp_.Encode(BuildPrompt(instruction), &pieces));
  if (static_cast<int>(pieces.size()) + 1 > max_tokens_)
    return nn::OutOfRangeError("prompt is " + std::to_string(pieces.size() + 1) + " tokens, limit " +
                               std::to_string(max_tokens_));
  ids->clear();
  ids->push_back(sp_.bos_id());
  ids->insert(ids->end(), pieces.begin(), pieces.end());
  return nn::Status::Ok();
}

int PromptTokenizer::vocab_size() const { return sp_.vocab_size(); }
int PromptTokenizer::bos_id() const { return sp_.bos_id(); }

}  // namespace lamem::encoder

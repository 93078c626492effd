#include "services/encoder/spm.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>

namespace lamem::encoder {

struct SentencePiece::Api {
  void* (*load)(const char*, char*, size_t);
  void (*free)(void*);
  int (*encode)(void*, const char*, size_t, int*, int, char*, size_t);
  int (*bos)(void*);
  int (*vocab)(void*);
};

namespace {

std::string ExeDir() {
  char buf[4096];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string p(buf, static_cast<size_t>(n));
  return p.substr(0, p.rfind('/'));
}

}  // namespace

SentencePiece::~SentencePiece() {
  if (handle_) api_->free(handle_);
}

static std::once_flag g_once;
static void* g_lib = nullptr;
static std::string g_error;

Status SentencePiece::Load(const std::string& model_path) {
  static Api api{};
  std::call_once(g_once, [] {
    std::vector<std::string> candidates;
    if (const char* env = std::getenv("LAMEM_SPM_LIB"); env && *env) candidates.push_back(env);
    const std::string dir = ExeDir();
    candidates.push_back(dir + "/liblamem_spm.so");
    candidates.push_back(dir + "/../lib/liblamem_spm.so");
    for (const auto& c : candidates) {
      g_lib = ::dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND);
      if (g_lib) break;
      g_error += c + ": " + ::dlerror() + "; ";
    }
    if (!g_lib) return;
    api.load = reinterpret_cast<void* (*)(const char*, char*, size_t)>(::dlsym(g_lib, "lamem_spm_load"));
    api.free = reinterpret_cast<void (*)(void*)>(::dlsym(g_lib, "lamem_spm_free"));
    api.encode = reinterpret_cast<int (*)(void*, const char*, size_t, int*, int, char*, size_t)>(
        ::dlsym(g_lib, "lamem_spm_encode"));
    api.bos = reinterpret_cast<int (*)(void*)>(::dlsym(g_lib, "lamem_spm_bos"));
    api.vocab = reinterpret_cast<int (*)(void*)>(::dlsym(g_lib, "lamem_spm_vocab"));
    if (!api.load || !api.free || !api.encode || !api.bos || !api.vocab) {
      g_error = "liblamem_spm.so lacks its entry points";
      g_lib = nullptr;
    }
  });
  if (!g_lib) return {ErrorCode::kNotFound, "tokenizer library not found: " + g_error};
  char err[512] = {0};
  void* h = api.load(model_path.c_str(), err, sizeof err);
  if (!h) return {ErrorCode::kNotFound, "tokenizer " + model_path + ": " + err};
  if (handle_) api_->free(handle_);
  api_ = &api;
  handle_ = h;
  return Status::Ok();
}

Status SentencePiece::Encode(const std::string& text, std::vector<int>* ids) const {
  if (!handle_) return {ErrorCode::kInternal, "tokenizer not loaded"};
  char err[512] = {0};
  ids->resize(text.size() + 8);  // SentencePiece never yields more pieces than bytes (+ a few)
  int n = api_->encode(handle_, text.data(), text.size(), ids->data(), static_cast<int>(ids->size()), err, sizeof err);
  if (n < 0) return {ErrorCode::kInvalidArgument, std::string("tokenizer: ") + err};
  if (n > static_cast<int>(ids->size())) {
    ids->resize(static_cast<size_t>(n));
    n = api_->encode(handle_, text.data(), text.size(), ids->data(), n, err, sizeof err);
    if (n < 0) return {ErrorCode::kInvalidArgument, std::string("tokenizer: ") + err};
  }
  ids->resize(static_cast<size_t>(n));
  return Status::Ok();
}

int SentencePiece::bos_id() const { return handle_ ? api_->bos(handle_) : -1; }
int SentencePiece::vocab_size() const { return handle_ ? api_->vocab(handle_) : 0; }

}  // namespace lamem::encoder

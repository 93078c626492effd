#include "common/service/checkpoint.h"

#include <sys/stat.h>

#include "common/nn/status.h"

namespace lamem::service {

Status Checkpoint::Open(const std::string& dir, std::unique_ptr<Checkpoint>* out) {
  struct stat st {};
  if (dir.empty() || ::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return {ErrorCode::kNotFound, "checkpoint: '" + dir + "' is not a directory"};
  }
  auto c = std::make_unique<Checkpoint>();
  c->dir = dir;
  LAMEM_RETURN_IF_ERROR(nn::WithContext(LoadConfig(c->Path("config.json"), &c->config), "checkpoint " + dir));
  LAMEM_RETURN_IF_ERROR(
      nn::WithContext(weights::SafeTensors::Open(c->Path("model.safetensors"), &c->weights), "checkpoint " + dir));
  c->model_id = c->config.name.empty() ? dir : c->config.name;
  *out = std::move(c);
  return Status::Ok();
}

}  // namespace lamem::service

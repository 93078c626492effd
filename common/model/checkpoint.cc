#include "common/model/checkpoint.h"

#include <sys/stat.h>

namespace lamem::weights {

namespace {
bool IsFile(const std::string& p) {
  struct stat sb;
  return stat(p.c_str(), &sb) == 0 && S_ISREG(sb.st_mode);
}
}  // namespace

nn::Status OpenCheckpoint(const std::string& dir, Checkpoint* out) {
  Checkpoint c;
  c.dir = dir;
  LAMEM_RETURN_IF_ERROR(LoadConfig(dir + "/config.json", &c.config));
  LAMEM_RETURN_IF_ERROR(SafeTensors::Open(dir + "/model.safetensors", &c.weights));
  c.tokenizer_path = dir + "/tokenizer.model";
  c.statistics_path = dir + "/dataset_statistics.json";
  for (const std::string* p : {&c.tokenizer_path, &c.statistics_path})
    if (!IsFile(*p)) return nn::NotFoundError("checkpoint " + dir + ": missing " + *p);
  *out = std::move(c);
  return nn::Status::Ok();
}

}  // namespace lamem::weights

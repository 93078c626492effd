// lamem-embed <checkpoint> <frame.png> <instruction> [state...]: one step of the model, its chunk printed.
#include <fstream>
#include <iostream>
#include <iterator>

#include "lamem/model.h"

int main(int argc, char** argv) {
  if (argc < 4) return std::cerr << "usage: lamem-embed <checkpoint> <frame.png> <instruction> [state...]\n", 2;
  std::unique_ptr<lamem::Model> model;
  std::unique_ptr<lamem::Episode> episode;
  lamem::Status s = lamem::Model::Load(argv[1], &model);
  if (s.ok()) s = model->OpenEpisode(/*episode_id=*/1, &episode);
  lamem::Observation obs;  // PNG by default; the state as config.json "state" declares it
  std::ifstream png(argv[2], std::ios::binary);
  obs.image.assign(std::istreambuf_iterator<char>(png), {});
  obs.instruction = argv[3];
  for (int i = 4; i < argc; ++i) obs.state.push_back(std::stof(argv[i]));
  lamem::ActionChunk chunk;
  if (s.ok()) s = episode->Step(obs, /*seed=*/7, &chunk);
  if (!s.ok()) return std::cerr << s.ToString() << "\n", 1;
  for (int r = 0; r < chunk.horizon; ++r, std::cout << "\n")
    for (int c = 0; c < chunk.dim; ++c) std::cout << chunk.at(r, c) << " ";
}

// Test helper: the engine golden fixtures written by
// training/fixtures/make_engine_fixtures.py (tests/fixtures/engine/).
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "common/model/config.h"
#include "common/nn/safetensors.h"

namespace lamem::testing {

inline std::string FixtureDir() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/tests/fixtures/engine";
}

struct EngineFixture {
  ModelConfig cfg;
  std::unique_ptr<weights::SafeTensors> model, golden;
  nlohmann::json meta;

  void Load() {
    const std::string d = FixtureDir();
    Status s = LoadConfig(d + "/config.json", &cfg);
    ASSERT_TRUE(s.ok()) << s.ToString();
    s = weights::SafeTensors::Open(d + "/model.safetensors", &model);
    ASSERT_TRUE(s.ok()) << s.ToString();
    s = weights::SafeTensors::Open(d + "/golden.safetensors", &golden);
    ASSERT_TRUE(s.ok()) << s.ToString();
    std::ifstream f(d + "/golden.json");
    std::stringstream ss;
    ss << f.rdbuf();
    meta = nlohmann::json::parse(ss.str());
  }
  nn::Mat Gold(const std::string& name) const {
    const auto* e = golden->Find(name);
    EXPECT_NE(e, nullptr) << name;
    nn::Mat m;
    if (!e) return m;
    Status s = golden->ReadMat(name, e->shape, &m);
    EXPECT_TRUE(s.ok()) << s.ToString();
    return m;
  }
};

}  // namespace lamem::testing

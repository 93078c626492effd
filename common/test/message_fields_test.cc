// message_fields.h against idl/lamem.idl: every struct of the IDL has a field
// list with the same names in the same order, so the converters and
// operator== expanded from the lists cannot drift from the wire schema.
#include "common/message_fields.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Fields = std::vector<std::string>;

// struct name -> member names, from the IDL text (comments removed).
std::map<std::string, Fields> IdlStructs(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string idl = std::regex_replace(text.str(), std::regex("//[^\n]*"), "");
  std::map<std::string, Fields> out;
  const std::regex body("struct\\s+(\\w+)\\s*\\{([^}]*)\\}");
  const std::regex member("(\\w+)\\s*;");
  for (std::sregex_iterator s(idl.begin(), idl.end(), body), end; s != end; ++s) {
    const std::string members = (*s)[2];
    Fields& f = out[(*s)[1]];
    for (std::sregex_iterator m(members.begin(), members.end(), member); m != end; ++m) f.push_back((*m)[1]);
  }
  return out;
}

#define LAMEM_NAME(f) #f,
#define LAMEM_LIST(T) {#T, {LAMEM_FIELDS_##T(LAMEM_NAME)}},
const std::map<std::string, Fields> kLists = {LAMEM_WIRE_MESSAGES(LAMEM_LIST)};
#undef LAMEM_LIST
#undef LAMEM_NAME

TEST(MessageFields, EveryIdlStructHasItsFieldsInIdlOrder) {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  ASSERT_NE(src, nullptr) << "LAMEM_SOURCE_DIR is not set";
  const auto idl = IdlStructs(std::string(src) + "/idl/lamem.idl");
  ASSERT_GE(idl.size(), 12u) << "the IDL parser found too few structs";
  for (const auto& [name, fields] : idl) {
    if (name == "Tensor") continue;  // converted by hand (dtype code, shape, data) in each vendor's converter
    auto it = kLists.find(name);
    ASSERT_NE(it, kLists.end()) << "idl struct " << name << " has no LAMEM_FIELDS_" << name << " in message_fields.h";
    EXPECT_EQ(it->second, fields) << name;
  }
  for (const auto& [name, fields] : kLists) EXPECT_TRUE(idl.count(name)) << name << " is not an IDL struct";
}

}  // namespace

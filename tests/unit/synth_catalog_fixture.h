// Shared by the catalog:ROOT synth suites: one sim-session dataset (sim_dataset.h) per suite, made once.
#pragma once
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "tests/unit/sim_dataset.h"
#include "tests/unit/test_synth_helpers.h"

namespace flarerig::synth::synth_test {

class SimCatalogSuite : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new std::filesystem::path(fresh_dir("catalog_root"));
    ASSERT_TRUE(make_sim_dataset(*root_, ""));
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*root_);
    delete root_;
    root_ = nullptr;
  }
  static std::string spec() { return "catalog:" + root_->string(); }
  inline static std::filesystem::path* root_ = nullptr;
};

}  // namespace flarerig::synth::synth_test

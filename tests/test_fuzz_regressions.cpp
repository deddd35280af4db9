// Replays every file of the fuzz corpora (seeds and the crash inputs fuzzing found) through
// the fuzz targets' bodies in the normal build: each must end without a crash.
#include <gtest/gtest.h>

#include <filesystem>

#include "fuzz/fuzz_bodies.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace {
int replay(const std::string& name, int (*body)(const std::uint8_t*, std::size_t)) {
  int n = 0;
  const fs::path dir = fs::path(TDCTM_SOURCE_DIR) / "tests" / "fuzz" / ("corpus_" + name);
  for (const auto& f : fs::directory_iterator(dir)) {
    const auto bytes = tdctm::test::slurp(f.path().string());
    body(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    ++n;
  }
  return n;
}
}  // namespace

TEST(FuzzRegressions, Scenario) { EXPECT_GE(replay("scenario", tdctm::fuzz::scenario_body), 3); }
TEST(FuzzRegressions, WorldFile) { EXPECT_GE(replay("worldfile", tdctm::fuzz::worldfile_body), 4); }
TEST(FuzzRegressions, Actions) { EXPECT_GE(replay("actions", tdctm::fuzz::actions_body), 2); }
TEST(FuzzRegressions, Checkpoint) { EXPECT_GE(replay("checkpoint", tdctm::fuzz::checkpoint_body), 1); }

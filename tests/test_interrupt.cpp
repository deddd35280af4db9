// Interruptions of real tdctm processes: SIGKILL and SIGINT during `train` and `compare`,
// then --resume, against an uninterrupted run of the same command.
#include <gtest/gtest.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <regex>

#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace tdctm::test;

namespace {

// K = 2 in a 300 m area with a few buildings; a small network: an episode takes milliseconds.
std::string small_scenario() {
  return write_file("interrupt_small.toml",
                    "[city]\narea_m = 300.0\nbuildings_per_km2 = 40.0\n[gts]\ncount = 2\n");
}

constexpr int kEpisodes = 40;

std::vector<std::string> train_args(const std::string& out, int checkpoint_every) {
  std::vector<std::string> a = {
      "train", "--scenario", small_scenario(), "--episodes", std::to_string(kEpisodes),
      "--out", out};
  for (const char* kv : {"hidden=32", "replay=4000", "warmup=100", "batch=32", "eval_every=10",
                         "eval_realizations=2"})
    a.insert(a.end(), {"--set", kv});
  a.insert(a.end(), {"--set", "checkpoint_every=" + std::to_string(checkpoint_every)});
  return a;
}

std::string shell_args(const std::vector<std::string>& a) {
  std::string s;
  for (const auto& x : a) s += (s.empty() ? "" : " ") + x;
  return s;
}


// train.csv rows are episodes 0, 1, ..., n - 1 in order, once each.
void expect_episodes_0_to(const std::vector<std::vector<std::string>>& rows, int n) {
  ASSERT_EQ(rows.size(), static_cast<size_t>(n) + 1);
  for (int i = 0; i < n; ++i) EXPECT_EQ(rows[i + 1][0], std::to_string(i)) << "row " << i + 1;
}

int resumed_at(const std::string& err) {
  std::smatch m;
  if (!std::regex_search(err, m, std::regex("resuming at episode ([0-9]+)"))) return -1;
  return std::stoi(m[1]);
}

}  // namespace

TEST(TrainInterrupt, SigkillThenResumeLosesAtMostTheEpisodesSinceTheLastCheckpoint) {
  const auto dir = temp_dir();
  const auto ref = dir + "/ref", run = dir + "/run";
  constexpr int kEvery = 2;
  // The uninterrupted run, alongside.
  const pid_t pref = spawn_tdctm(train_args(ref, kEvery), dir + "/ref.out", dir + "/ref.err");
  const pid_t pid = spawn_tdctm(train_args(run, kEvery), dir + "/run.out", dir + "/run.err");
  ASSERT_GT(pref, 0);
  ASSERT_GT(pid, 0);
  // Once two checkpoints are on disk, SIGKILL: no handler, no last checkpoint.
  size_t seen = 0;
  int code = -1;
  ASSERT_TRUE(poll_until(
      pid,
      [&] {
        seen = count_lines(run + "/train.csv");
        return seen >= 1 + 2 * kEvery && fs::exists(run + "/checkpoint.bin");
      },
      60, &code))
      << "the run ended (" << code << ") before two checkpoints: " << slurp(dir + "/run.err");
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  ASSERT_EQ(wait_exit(pid), 128 + SIGKILL) << "it finished before the kill";
  const int rows_seen = static_cast<int>(seen) - 1;
  ASSERT_LT(rows_seen, kEpisodes);
  // On disk: whole files (renamed into place), episodes 0..R-1.
  const auto at_kill = read_csv_rows(run + "/train.csv");
  const int rows_at_kill = static_cast<int>(at_kill.size()) - 1;
  expect_episodes_0_to(at_kill, rows_at_kill);

  const auto r = run_tdctm(shell_args(train_args(run, kEvery)) + " --resume");
  ASSERT_EQ(r.code, 0) << r.err;
  const int n = resumed_at(r.err);
  // The checkpoint covers every row that was on disk (checkpoint first, then the logs), so
  // nothing the files showed is lost or repeated; what was lost is the episodes after it
  // (less than one checkpoint interval, plus the one in flight).
  EXPECT_GE(n, rows_at_kill) << r.err;
  EXPECT_GE(n, rows_seen);
  EXPECT_EQ(n % kEvery, 0);
  EXPECT_LT(n, kEpisodes);

  ASSERT_EQ(wait_exit(pref), 0) << slurp(dir + "/ref.err");
  const auto got = read_csv_rows(run + "/train.csv"), want = read_csv_rows(ref + "/train.csv");
  expect_episodes_0_to(got, kEpisodes);
  // Bit for bit (rewards at 10 significant digits, losses, steps, ...), wall time aside.
  EXPECT_EQ(without(got, {"wall_s"}), without(want, {"wall_s"}));
  EXPECT_EQ(without(read_csv_rows(run + "/eval.csv"), {"wall_s"}),
            without(read_csv_rows(ref + "/eval.csv"), {"wall_s"}));
  EXPECT_EQ(slurp(run + "/actor.bin"), slurp(ref + "/actor.bin"));
}

TEST(TrainInterrupt, SigintWritesALastCheckpointAndExits130) {
  const auto dir = temp_dir();
  const auto ref = dir + "/ref", run = dir + "/run";
  // No periodic checkpoint: the one on disk can only be the interrupt's.
  const pid_t pref = spawn_tdctm(train_args(ref, 1000), dir + "/ref.out", dir + "/ref.err");
  const pid_t pid = spawn_tdctm(train_args(run, 1000), dir + "/run.out", dir + "/run.err");
  ASSERT_GT(pref, 0);
  ASSERT_GT(pid, 0);
  int code = -1;
  ASSERT_TRUE(poll_until(
      pid, [&] { return slurp(dir + "/run.err").find("train episode ") != std::string::npos; }, 60,
      &code))
      << "ended (" << code << "): " << slurp(dir + "/run.err");
  EXPECT_FALSE(fs::exists(run + "/checkpoint.bin"));
  ASSERT_EQ(kill(pid, SIGINT), 0);
  EXPECT_EQ(wait_exit(pid), 130);
  const auto err = slurp(dir + "/run.err");
  EXPECT_NE(err.find("tdctm: interrupted: stopped after episode "), std::string::npos) << err;
  EXPECT_NE(err.find("--resume continues"), std::string::npos) << err;
  ASSERT_TRUE(fs::exists(run + "/checkpoint.bin"));
  const auto at_stop = read_csv_rows(run + "/train.csv");
  const int stopped = static_cast<int>(at_stop.size()) - 1;
  expect_episodes_0_to(at_stop, stopped);
  EXPECT_GE(stopped, 1);
  EXPECT_LT(stopped, kEpisodes);

  const auto r = run_tdctm(shell_args(train_args(run, 1000)) + " --resume");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(resumed_at(r.err), stopped) << r.err;  // nothing lost
  ASSERT_EQ(wait_exit(pref), 0) << slurp(dir + "/ref.err");
  const auto got = read_csv_rows(run + "/train.csv");
  expect_episodes_0_to(got, kEpisodes);
  EXPECT_EQ(without(got, {"wall_s"}), without(read_csv_rows(ref + "/train.csv"), {"wall_s"}));
  EXPECT_EQ(slurp(run + "/actor.bin"), slurp(ref + "/actor.bin"));
}

namespace {

// Enough runs, each a scan run a few ms, an aco run about 70 ms on one thread, to be stopped in the
// middle.
std::vector<std::string> compare_args(const std::string& out, const std::string& solvers,
                                      int realizations = 16) {
  return {"compare",
          "--solvers",
          solvers,
          "--K",
          "12",
          "--realizations",
          std::to_string(realizations),
          "--jobs",
          "1",
          "--out",
          out,
          "--no-figures",
          "--quiet"};
}
const std::string kSolvers = "scan,aco:iterations=3000";
const std::vector<std::string> kRunTiming = {"prepare_s", "plan_s", "act_s", "decision_us"};
const std::vector<std::string> kSummaryTiming = {"prepare_s", "plan_s_mean", "decision_us_mean"};

std::string journal(const std::string& out) { return out + "/.partial/runs.jsonl"; }

size_t journal_runs(const std::string& out) {
  return count_lines(journal(out), "\"type\":\"run\"");
}

int resumed_runs(const std::string& err) {
  std::smatch m;
  if (!std::regex_search(err, m, std::regex("resuming: ([0-9]+) of ([0-9]+) runs already done")))
    return -1;
  return std::stoi(m[1]);
}

// Starts the comparison into `out` and stops it with `sig` once `runs` runs are journaled.
// Returns the runs journaled when the signal was sent.
size_t start_and_stop(const std::string& dir, const std::string& out, int sig, size_t runs,
                      int expect_code) {
  const pid_t pid = spawn_tdctm(compare_args(out, kSolvers), dir + "/stop.out", dir + "/stop.err");
  EXPECT_GT(pid, 0);
  size_t seen = 0;
  int code = -1;
  const bool ok = poll_until(
      pid, [&] { return (seen = journal_runs(out)) >= runs; }, 60, &code);
  EXPECT_TRUE(ok) << "ended (" << code << ") first: " << slurp(dir + "/stop.err");
  if (!ok) return 0;
  kill(pid, sig);
  EXPECT_EQ(wait_exit(pid), expect_code) << slurp(dir + "/stop.err");
  EXPECT_FALSE(fs::exists(out + "/runs.csv"));  // no final file from a partial comparison
  EXPECT_TRUE(fs::exists(journal(out)));
  return seen;
}

void expect_same_outputs(const std::string& got, const std::string& want) {
  const auto a = read_csv_rows(got + "/runs.csv"), b = read_csv_rows(want + "/runs.csv");
  ASSERT_EQ(a.size(), 1u + 2 * 16);
  EXPECT_EQ(without(a, kRunTiming), without(b, kRunTiming));
  EXPECT_EQ(without(read_csv_rows(got + "/summary.csv"), kSummaryTiming),
            without(read_csv_rows(want + "/summary.csv"), kSummaryTiming));
  for (const auto& e : fs::directory_iterator(want + "/trajectories"))
    EXPECT_EQ(slurp(got + "/trajectories/" + e.path().filename().string()), slurp(e.path()))
        << e.path();
  for (const char* f : {"summary.md", "results.sqlite", "meta.json"})
    EXPECT_TRUE(fs::exists(got + "/" + f)) << f;
  EXPECT_FALSE(fs::exists(got + "/.partial")) << "the journal outlived the final files";
}

}  // namespace

TEST(CompareInterrupt, SigintThenResumeEqualsAnUninterruptedRun) {
  const auto dir = temp_dir();
  const auto ref = dir + "/ref", out = dir + "/out";
  const pid_t pref = spawn_tdctm(compare_args(ref, kSolvers), dir + "/ref.out", dir + "/ref.err");
  const size_t seen = start_and_stop(dir, out, SIGINT, 18, 130);
  const auto err = slurp(dir + "/stop.err");
  EXPECT_NE(err.find("tdctm: interrupted: "), std::string::npos) << err;
  EXPECT_NE(err.find("the same command with --resume continues"), std::string::npos) << err;
  const size_t kept = journal_runs(out);
  EXPECT_GE(kept, seen);
  EXPECT_LT(kept, 32u);

  auto args = compare_args(out, kSolvers);
  *(std::find(args.begin(), args.end(), "--jobs") + 1) = "2";  // results do not depend on it
  const auto r = run_tdctm(shell_args(args) + " --resume");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(resumed_runs(r.err), static_cast<int>(kept)) << r.err;
  ASSERT_EQ(wait_exit(pref), 0) << slurp(dir + "/ref.err");
  expect_same_outputs(out, ref);
}

TEST(CompareInterrupt, SigkillWithATornJournalLineThenResume) {
  const auto dir = temp_dir();
  const auto ref = dir + "/ref", out = dir + "/out";
  const pid_t pref = spawn_tdctm(compare_args(ref, kSolvers), dir + "/ref.out", dir + "/ref.err");
  start_and_stop(dir, out, SIGKILL, 20, 128 + SIGKILL);
  const size_t kept = journal_runs(out);
  // A write cut short by the kill: half a line at the end.
  std::ofstream(journal(out), std::ios::app) << "{\"type\":\"run\",\"scenario\":\"0123";
  const auto backup = slurp(journal(out));
  const auto r = run_tdctm(shell_args(compare_args(out, kSolvers)) + " --resume");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(resumed_runs(r.err), static_cast<int>(kept)) << r.err;
  ASSERT_EQ(wait_exit(pref), 0) << slurp(dir + "/ref.err");
  expect_same_outputs(out, ref);

  // Without --resume, a journal left by an unfinished run is replaced, and stderr says so.
  fs::create_directories(out + "/.partial");
  std::ofstream(journal(out)) << backup;
  const auto fresh = run_tdctm(shell_args(compare_args(out, "scan", 2)));
  ASSERT_EQ(fresh.code, 0) << fresh.err;
  EXPECT_NE(fresh.err.find("replacing the journal of an earlier, unfinished comparison"),
            std::string::npos)
      << fresh.err;
  EXPECT_EQ(read_csv_rows(out + "/runs.csv").size(), 1u + 2);
  EXPECT_FALSE(fs::exists(out + "/.partial"));
}

TEST(CompareInterrupt, ResumeOfAnotherCommandIsRefusedWithExit2) {
  const auto dir = temp_dir();
  const auto out = dir + "/out";
  auto r = run_tdctm(shell_args(compare_args(out, kSolvers)) + " --resume");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("no interrupted comparison to continue"), std::string::npos) << r.err;
  start_and_stop(dir, out, SIGKILL, 1, 128 + SIGKILL);
  const auto before = slurp(journal(out));
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  } cases[] = {
      {compare_args(out, "scan"), "solvers: scan,aco:iterations=3000 in the journal, scan here"},
      {compare_args(out, "scan,aco:iterations=3001"), "solvers: "},
      {compare_args(out, kSolvers, 9), "realizations: 16 in the journal, 9 here"},
  };
  for (auto& c : cases) {
    r = run_tdctm(shell_args(c.args) + " --resume");
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err.rfind("tdctm: error: --resume: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("written by another comparison (" + c.expect), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty());
  }
  auto other_k = compare_args(out, kSolvers);
  other_k[4] = "13";
  r = run_tdctm(shell_args(other_k) + " --resume");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("scenarios: K=12 ("), std::string::npos) << r.err;
  EXPECT_EQ(slurp(journal(out)), before);  // a refusal leaves the journal alone
}

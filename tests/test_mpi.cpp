// `mpirun -n N tdctm compare` (harness/mpi.hpp): the same files as one process, bar
// the wall-clock columns and the rank that did each unit; a training on one rank serves the
// others through the cache; a killed rank loses only the units in flight and --resume redoes
// only what is missing. Built only with MPI (tests/CMakeLists.txt). As root, OpenMPI needs
// --allow-run-as-root (the environment variables below say it once for every call).
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace tdctm::test;

namespace {

const std::string kSolvers =
    "scan,greedy,aco:iterations=2000,"
    "ddpg:episodes=20:hidden=16:warmup=200:batch=32:models_dir=:progress=false";

// DDPG's cache is "cache" relative to the working folder: the solver's label (in runs.csv and
// the trajectory file names) is then the same in every run, and each run folder has a fresh one.
std::string compare_cmd(const std::string& out, int realizations) {
  return "compare --solvers " + kSolvers + ":cache_dir=cache --K 6 --realizations " +
         std::to_string(realizations) + " --jobs 1 --no-figures --out " + out + " --quiet";
}

// tdctm in folder `dir` (created), alone (n = 0) or under mpirun -n n.
std::string in_dir(const std::string& dir, int n) {
  fs::create_directories(dir);
  std::string launcher;
  if (n > 0)
    launcher = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ") +
               TDCTM_MPIEXEC + " --oversubscribe -n " + std::to_string(n) + " ";
  return "cd " + dir + " && " + launcher + TDCTM_BINARY + " ";
}

int sh(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}


const std::vector<std::string> kRunWall = {"prepare_s", "plan_s", "act_s", "decision_us", "rank"};
const std::vector<std::string> kSummaryWall = {"prepare_s", "plan_s_mean", "decision_us_mean"};

// The SQLite runs table, row by row, without its wall-clock columns.
std::vector<std::string> sqlite_runs(const std::string& db_path) {
  sqlite3* db = nullptr;
  std::vector<std::string> rows;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return rows;
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT * FROM runs ORDER BY rowid", -1, &st, nullptr);
  while (st && sqlite3_step(st) == SQLITE_ROW) {
    std::string row;
    for (int c = 0; c < sqlite3_column_count(st); ++c) {
      const std::string name = sqlite3_column_name(st, c);
      if (name == "plan_s" || name == "act_s" || name == "decision_us") continue;
      const auto* t = sqlite3_column_text(st, c);
      row += name + "=" + (t ? reinterpret_cast<const char*>(t) : "NULL") + ";";
    }
    rows.push_back(row);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return rows;
}

void expect_same_outputs(const std::string& got, const std::string& ref) {
  EXPECT_EQ(without(read_csv_rows(got + "/runs.csv"), kRunWall),
            without(read_csv_rows(ref + "/runs.csv"), kRunWall));
  EXPECT_EQ(without(read_csv_rows(got + "/summary.csv"), kSummaryWall),
            without(read_csv_rows(ref + "/summary.csv"), kSummaryWall));
  size_t files = 0;
  for (const auto& f : fs::directory_iterator(ref + "/trajectories")) {
    EXPECT_EQ(slurp(got + "/trajectories/" + f.path().filename().string()), slurp(f.path().string()))
        << f.path().filename();
    ++files;
  }
  EXPECT_EQ(files, 5u);  // four solvers' paths and the city they flew in
  const auto a = sqlite_runs(got + "/results.sqlite"), b = sqlite_runs(ref + "/results.sqlite");
  EXPECT_FALSE(b.empty());
  EXPECT_EQ(a, b);
}

// Ranks that did runs, from runs.csv's rank column.
std::set<std::string> ranks_of(const std::string& out) {
  const auto rows = read_csv_rows(out + "/runs.csv");
  const auto col = std::find(rows[0].begin(), rows[0].end(), "rank") - rows[0].begin();
  std::set<std::string> r;
  for (size_t i = 1; i < rows.size(); ++i) r.insert(rows[i][col]);
  return r;
}

}  // namespace

TEST(Mpi, EveryRankCountGivesTheFilesOfOneProcess) {
  const auto dir = temp_dir();
  const std::string ref = dir + "/ref/out";
  ASSERT_EQ(sh(in_dir(dir + "/ref", 0) + compare_cmd(ref, 6) + " 2>" + dir + "/ref.err"), 0)
      << slurp(dir + "/ref.err");
  for (int n : {1, 2, 3}) {
    SCOPED_TRACE("mpirun -n " + std::to_string(n));
    const std::string run = dir + "/n" + std::to_string(n), out = run + "/out";
    // A fresh cache: the DDPG training happens in this run, on whichever rank gets it.
    const int code = sh(in_dir(run, n) + compare_cmd(out, 6) + " >" + out + ".out 2>" + out + ".err");
    ASSERT_EQ(code, 0) << slurp(out + ".err");
    expect_same_outputs(out, ref);
    const auto meta = nlohmann::json::parse(slurp(out + "/meta.json"));
    EXPECT_EQ(meta["mpi_ranks"], n);
    // The command names the launcher when there was one.
    const auto cmd = meta["command"].get<std::string>();
    if (n > 1) EXPECT_EQ(cmd.rfind("mpirun -n " + std::to_string(n) + " ", 0), 0u) << cmd;
    else EXPECT_EQ(cmd.find("mpirun"), std::string::npos) << cmd;
    for (const auto& rank : ranks_of(out)) EXPECT_LT(std::stoi(rank), n) << rank;
    if (n == 3) EXPECT_GE(ranks_of(out).size(), 2u) << "the runs went to one rank only";
    // One trained actor in the cache, whichever rank trained it.
    size_t actors = 0;
    for (const auto& f : fs::directory_iterator(run + "/cache"))
      actors += f.path().extension() == ".actor";
    EXPECT_EQ(actors, 1u);
    // The summary on stdout comes once (from rank 0).
    const auto text = slurp(out + ".out");
    EXPECT_EQ(std::regex_search(text, std::regex("\\| scenario \\| solver \\|")), true) << text;
    EXPECT_EQ(text.find("| scenario | solver |"), text.rfind("| scenario | solver |")) << text;
  }
}

TEST(Mpi, AKilledRankLosesOnlyItsUnitsAndResumeRedoesTheRest) {
  const auto dir = temp_dir();
  const std::string ref = dir + "/ref/out", out = dir + "/run/out";
  const int realizations = 30;
  ASSERT_EQ(sh(in_dir(dir + "/ref", 0) + compare_cmd(ref, realizations) + " 2>" + dir + "/ref.err"), 0)
      << slurp(dir + "/ref.err");
  // Two ranks; once the journal holds a few runs, rank 1's process is killed (SIGKILL).
  const std::string cmd = "export TDCTM_TEST_TAG=" + dir + "; " + in_dir(dir + "/run", 2) +
                          compare_cmd(out, realizations);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", (cmd + " >" + out + ".out 2>" + out + ".err").c_str(), nullptr);
    _exit(127);
  }
  const std::string journal = out + "/.partial/runs.jsonl";
  ASSERT_TRUE(poll_until(pid, [&] { return count_lines(journal, "\"type\":\"run\"") >= 8; }, 120))
      << slurp(out + ".err");
  // Rank 1: the tdctm process whose environment says OMPI_COMM_WORLD_RANK=1.
  pid_t victim = -1;
  for (const auto& p : fs::directory_iterator("/proc")) {
    const std::string env = slurp(p.path().string() + "/environ");
    const std::string exe = slurp(p.path().string() + "/cmdline");
    if (exe.find(TDCTM_BINARY) == 0 && env.find(std::string("OMPI_COMM_WORLD_RANK=1") + '\0') != std::string::npos &&
        env.find(std::string("TDCTM_TEST_TAG=") + dir) != std::string::npos)
      victim = std::stoi(p.path().filename().string());
  }
  ASSERT_GT(victim, 0) << "rank 1 not found";
  kill(victim, SIGKILL);
  int st = 0;
  waitpid(pid, &st, 0);
  EXPECT_NE(WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st), 0);
  const size_t kept = count_lines(journal, "\"type\":\"run\"");
  EXPECT_GE(kept, 8u);
  EXPECT_LT(kept, 4u * realizations);
  // Resumed (under MPI again): only what is missing is done, and the files are one process's.
  const int code = sh(in_dir(dir + "/run", 2) + compare_cmd(out, realizations) + " --resume >" +
                      out + ".out2 2>" + out + ".err2");
  ASSERT_EQ(code, 0) << slurp(out + ".err2");
  std::smatch m;
  const std::string err = slurp(out + ".err2");
  ASSERT_TRUE(std::regex_search(err, m, std::regex("resuming: ([0-9]+) of ([0-9]+) runs"))) << err;
  // Nothing the journal held is done again (a line torn by the kill is dropped).
  const size_t resumed = std::stoul(m[1]);
  EXPECT_TRUE(resumed == kept || resumed + 1 == kept) << resumed << " of " << kept;
  expect_same_outputs(out, ref);
  EXPECT_FALSE(fs::exists(journal));
}

TEST(Mpi, TheTrainingsOfASweepGoToDifferentRanks) {
  // Two scenarios, one DDPG training each: one farm of preparations for the whole sweep, so
  // that with two ranks each trains one (at the same time), and the runs still equal one
  // process's.
  const auto dir = temp_dir();
  const std::string args =
      "compare --solvers ddpg:episodes=60:hidden=16:warmup=200:batch=32:models_dir=:progress=false:"
      "cache_dir=cache --K 5,6 --realizations 3 --jobs 1 --quiet --no-figures --out ";
  ASSERT_EQ(sh(in_dir(dir + "/ref", 0) + args + dir + "/ref/out 2>" + dir + "/ref.err"), 0)
      << slurp(dir + "/ref.err");
  ASSERT_EQ(sh(in_dir(dir + "/n2", 2) + args + dir + "/n2/out 2>" + dir + "/n2.err"), 0)
      << slurp(dir + "/n2.err");
  EXPECT_EQ(without(read_csv_rows(dir + "/n2/out/runs.csv"), kRunWall),
            without(read_csv_rows(dir + "/ref/out/runs.csv"), kRunWall));
  const auto meta = nlohmann::json::parse(slurp(dir + "/n2/out/meta.json"));
  std::set<int> ranks;
  for (const auto& sc : meta["scenarios"]) ranks.insert(sc["solvers"][0]["rank"].get<int>());
  EXPECT_EQ(ranks, (std::set<int>{0, 1}));
  size_t actors = 0;
  for (const auto& f : fs::directory_iterator(dir + "/n2/cache")) actors += f.path().extension() == ".actor";
  EXPECT_EQ(actors, 2u);
}

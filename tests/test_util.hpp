// Helpers shared by the tests: running the real tdctm binary, small scenarios.
#pragma once
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace tdctm::test {

struct CmdResult {
  int code = -1;
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string temp_dir() {
  std::string t = "/tmp/tdctm_test_XXXXXX";
  if (!mkdtemp(t.data())) std::abort();
  return t;
}

// Runs `tdctm ARGS` through the shell; returns its exit code and outputs.
inline CmdResult run_tdctm(const std::string& args) {
  static const std::string dir = temp_dir();
  static int counter = 0;
  const std::string base = dir + "/cmd" + std::to_string(counter++);
  const std::string cmd = std::string(TDCTM_BINARY) + " " + args + " >" + base + ".out 2>" +
                          base + ".err </dev/null";
  const int st = std::system(cmd.c_str());
  CmdResult r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  return r;
}

inline std::string write_file(const std::string& name, const std::string& text) {
  static const std::string dir = temp_dir();
  const std::string path = dir + "/" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Starts `tdctm ARGS` (no shell) with stdout and stderr into the given files and stdin from
// /dev/null; returns its pid.
inline pid_t spawn_tdctm(const std::vector<std::string>& args, const std::string& out_path,
                         const std::string& err_path) {
  std::vector<std::string> all{TDCTM_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// Waits for the process; its exit code, or 128 + the signal that ended it.
inline int wait_exit(pid_t pid) {
  int st = 0;
  if (waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

// Polls pred every millisecond until it holds (true), the process exits or the timeout
// passes (false; an exited process is reaped and its code stored in *exit_code).
inline bool poll_until(pid_t pid, const std::function<bool()>& pred, double timeout_s,
                       int* exit_code = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
    if (pred()) return true;
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) {
      if (exit_code) *exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      return pred();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

// Lines of a text file (0 if it does not exist); count only those containing `with`.
inline size_t count_lines(const std::string& path, const std::string& with = "") {
  std::ifstream in(path);
  size_t n = 0;
  for (std::string line; std::getline(in, line);)
    if (with.empty() || line.find(with) != std::string::npos) ++n;
  return n;
}

// A CSV file as rows of fields (quoted fields with commas kept whole).
inline std::vector<std::vector<std::string>> read_csv_rows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(path));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::string cur;
    bool q = false;
    for (char c : line) {
      if (c == '"') q = !q;
      else if (c == ',' && !q) f.push_back(cur), cur.clear();
      else cur += c;
    }
    f.push_back(cur);
    rows.push_back(f);
  }
  return rows;
}

// Rows of a CSV file without the named columns (wall-clock time, the MPI rank).
inline std::vector<std::vector<std::string>> without(const std::vector<std::vector<std::string>>& rows,
                                                     const std::vector<std::string>& drop) {
  if (rows.empty()) return rows;
  std::vector<size_t> keep;
  for (size_t i = 0; i < rows[0].size(); ++i)
    if (std::find(drop.begin(), drop.end(), rows[0][i]) == drop.end()) keep.push_back(i);
  std::vector<std::vector<std::string>> out;
  for (const auto& r : rows) {
    std::vector<std::string> x;
    for (size_t i : keep) x.push_back(i < r.size() ? r[i] : "<missing>");
    out.push_back(x);
  }
  return out;
}

}  // namespace tdctm::test

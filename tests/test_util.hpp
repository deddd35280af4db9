// Helpers shared by the tests: running the real tdctm binary, small scenarios.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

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

}  // namespace tdctm::test

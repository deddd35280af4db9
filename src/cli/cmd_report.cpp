// The figures and the HTML report of a compare folder: `compare` draws them when it has
// written its results (unless --no-figures), `tdctm report DIR` draws them again. The drawing
// is the Python scripts' (matplotlib for the PNG/SVG figures, plotly for the 3D page): those
// are the well-kept libraries for it, and C++ has none as good.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "common.hpp"

namespace tdctm::cli {

namespace fs = std::filesystem;

namespace {

// The folder holding plot.py and report.py: the source tree's scripts/ when it is there (a
// build), else the installed share/tdctm/scripts.
std::string scripts_dir() {
  std::error_code ec;
  const fs::path source = fs::path(TDCTM_SOURCE_DIR_STR) / "scripts";
  if (fs::exists(source / "report.py", ec)) return source.string();
  return TDCTM_INSTALLED_SCRIPTS_STR;
}

// The interpreter the scripts run with: $TDCTM_PYTHON, else the system's /usr/bin/python3
// (where Debian's python3-matplotlib and python3-plotly are), else python3 on the PATH.
std::string python() {
  if (const char* p = std::getenv("TDCTM_PYTHON"); p && *p) return p;
  std::error_code ec;
  if (fs::exists("/usr/bin/python3", ec)) return "/usr/bin/python3";
  return "python3";
}

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Runs `python SCRIPT ARGS` with stderr joined to stdout; returns the exit status and keeps
// the output in *text.
int run_script(const std::string& script, const std::string& args, std::string* text) {
  const std::string cmd =
      quoted(python()) + " " + quoted(scripts_dir() + "/" + script) + " " + args + " 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) {
    *text = "cannot start " + python();
    return 127;
  }
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe.get())) > 0) text->append(buf.data(), n);
  const int status = pclose(pipe.release());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

// The last non-empty line of a script's output (its error message).
std::string last_line(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

}  // namespace

bool draw_figures(const std::string& dir, std::string* why) {
  const std::string d = quoted(dir);
  std::string text;
  if (run_script("plot.py", "compare " + d, &text) != 0) {
    *why = "scripts/plot.py: " + last_line(text);
    return false;
  }
  text.clear();
  if (run_script("report.py", d, &text) != 0) {
    *why = "scripts/report.py: " + last_line(text);
    return false;
  }
  return true;
}

void register_report(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto* sub = app.add_subcommand(
      "report",
      "Draw the figures (DIR/fig_*.png, .svg) and the HTML report (DIR/report.html: summary, "
      "mission time, 3D trajectories over the city; opens offline) of a compare folder");
  sub->add_option("dir", *dir, "A folder `tdctm compare` wrote (its --out)")->required();
  sub->callback([dir] {
    std::error_code ec;
    if (!fs::exists(fs::path(*dir) / "summary.csv", ec))
      throw UsageError("tdctm report: " + *dir + ": no summary.csv here (give the --out folder of "
                       "a `tdctm compare`)");
    std::string why;
    if (!draw_figures(*dir, &why)) throw UsageError("tdctm report: " + why);
    std::cerr << "wrote " << *dir << "/fig_*.{png,svg} and " << *dir << "/report.html\n";
  });
}

}  // namespace tdctm::cli

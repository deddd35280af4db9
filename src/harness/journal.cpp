#include "journal.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

namespace tdctm::harness::detail {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kKind = "tdctm compare journal";
constexpr int kVersion = 1;

double num(const json& j) {
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
}

Status status_of(const std::string& s) {
  for (Status x : {Status::kSolved, Status::kApproximate, Status::kTimeout, Status::kInfeasible,
                   Status::kFailed})
    if (s == to_string(x)) return x;
  throw std::runtime_error("unknown status \"" + s + "\"");
}

}  // namespace

json run_json(const std::string& sh, const std::string& solver, const RunRecord& r) {
  const auto& m = r.metrics;
  json traj = json::array();
  for (const auto& t : r.trajectory)
    traj.push_back(
        {t.n, t.position.x, t.position.y, t.position.z, t.served, t.hover_s, t.time_s, t.woken,
         t.energy_j});
  return {{"type", "run"},
          {"scenario", sh},
          {"solver", solver},
          {"realization", r.realization},
          {"start", {r.start.x, r.start.y, r.start.z}},
          {"fading_seed", r.fading_seed},
          {"status", r.status},
          {"error", r.error},
          {"metrics",
           {{"success", m.success},
            {"mission_time_s", m.mission_time_s},
            {"steps", m.steps},
            {"flight_distance_m", m.flight_distance_m},
            {"hover_time_s", m.hover_time_s},
            {"served", m.served},
            {"violations", m.violations},
            {"energy_j", m.energy_j}}},
          {"plan_s", r.plan_s},
          {"act_s", r.act_s},
          {"decision_us", r.decision_us},
          {"rank", r.rank},
          {"trajectory", traj}};
}

RunRecord run_of(const json& j) {
  RunRecord r;
  r.realization = j.at("realization").get<int>();
  const auto& s = j.at("start");
  r.start = {num(s.at(0)), num(s.at(1)), num(s.at(2))};
  r.fading_seed = j.at("fading_seed").get<std::uint64_t>();
  r.status = j.at("status").get<std::string>();
  r.error = j.at("error").get<std::string>();
  const auto& m = j.at("metrics");
  r.metrics.success = m.at("success").get<bool>();
  r.metrics.mission_time_s = num(m.at("mission_time_s"));
  r.metrics.steps = m.at("steps").get<int>();
  r.metrics.flight_distance_m = num(m.at("flight_distance_m"));
  r.metrics.hover_time_s = num(m.at("hover_time_s"));
  r.metrics.served = m.at("served").get<int>();
  r.metrics.violations = m.at("violations").get<int>();
  r.metrics.energy_j = m.contains("energy_j") ? num(m.at("energy_j")) : 0.0;
  r.plan_s = num(j.at("plan_s"));
  r.act_s = num(j.at("act_s"));
  r.decision_us = num(j.at("decision_us"));
  r.rank = j.value("rank", 0);
  for (const auto& t : j.at("trajectory"))
    r.trajectory.push_back({t.at(0).get<int>(),
                            {num(t.at(1)), num(t.at(2)), num(t.at(3))},
                            t.at(4).get<int>(),
                            num(t.at(5)),
                            num(t.at(6)),
                            t.at(7).get<std::vector<int>>(),
                            t.size() > 8 ? num(t.at(8)) : 0.0});
  return r;
}

json summary_json(const std::string& sh, const std::string& solver, const Summary& s) {
  json prog = json::array();
  for (const auto& p : s.progress) prog.push_back({p.time_s, p.iteration, p.value});
  return {{"type", "prepare"},          {"scenario", sh},
          {"solver", solver},           {"status", to_string(s.status)},
          {"message", s.message},       {"wall_s", s.wall_s},
          {"iterations", s.iterations}, {"progress_label", s.progress_label},
          {"progress", prog},           {"extra", s.extra},
          {"decided_by", s.decided_by}};
}

Summary summary_of(const json& j) {
  Summary s;
  s.status = status_of(j.at("status").get<std::string>());
  s.message = j.at("message").get<std::string>();
  s.wall_s = num(j.at("wall_s"));
  s.iterations = j.at("iterations").get<long>();
  s.progress_label = j.at("progress_label").get<std::string>();
  for (const auto& p : j.at("progress"))
    s.progress.push_back({num(p.at(0)), p.at(1).get<long>(), num(p.at(2))});
  s.extra = j.at("extra");
  s.decided_by = j.value("decided_by", std::string());
  return s;
}

namespace {

std::string labels(const json& list) {
  std::string out;
  for (const auto& x : list) {
    out += (out.empty() ? "" : ",") + x.at("label").get<std::string>();
    if (x.contains("hash")) out += " (" + x.at("hash").get<std::string>() + ")";
  }
  return out.empty() ? "(none)" : out;
}

// What differs between the journal's identity and this command's, in words.
std::string difference(const json& there, const json& here) {
  if (there.value("realizations", -1) != here.value("realizations", -1))
    return "realizations: " + there.value("realizations", json(nullptr)).dump() +
           " in the journal, " + here.value("realizations", json(nullptr)).dump() + " here";
  if (there.value("scenarios", json()) != here.value("scenarios", json()))
    return "scenarios: " + labels(there.value("scenarios", json::array())) + " in the journal, " +
           labels(here.value("scenarios", json::array())) + " here";
  const auto a = there.value("solvers", json::array()), b = here.value("solvers", json::array());
  json la = json::array(), lb = json::array();
  for (const auto& x : a) la.push_back({{"label", x.value("label", "?")}});
  for (const auto& x : b) lb.push_back({{"label", x.value("label", "?")}});
  if (la != lb) return "solvers: " + labels(la) + " in the journal, " + labels(lb) + " here";
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i] != b[i])
      return "the resolved options of solver " + b[i].value("label", "?") + " differ";
  return "identity differs";
}

}  // namespace

std::unique_ptr<Journal> Journal::create(const std::string& path, const json& identity,
                                         const std::string& started) {
  fs::create_directories(fs::path(path).parent_path());
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot create the journal " + path);
  std::unique_ptr<Journal> j(new Journal(path, f));
  j->started_ = started;
  j->write_line(
      {{"kind", kKind}, {"version", kVersion}, {"identity", identity}, {"started", started}});
  return j;
}

std::unique_ptr<Journal> Journal::resume(const std::string& path, const json& identity) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ResumeError("--resume: no interrupted comparison to continue: " + path +
                      " does not exist (run without --resume)");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  in.close();
  const std::string where = "--resume: " + path + ": ";
  // Complete lines end in '\n'; a fragment after the last one is a torn write.
  size_t pos = 0, valid = 0;
  int line_no = 0;
  std::string started;
  std::map<RunKey, RunRecord> runs;
  std::map<PrepKey, Summary> preps;
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) break;  // torn last line: dropped
    const std::string line = text.substr(pos, nl - pos);
    ++line_no;
    json j;
    try {
      j = json::parse(line);
    } catch (const std::exception&) {
      if (nl + 1 == text.size() && line_no > 1) break;  // a damaged last line: dropped too
      throw ResumeError(where + "line " + std::to_string(line_no) +
                        " is not JSON: the journal is corrupted (run without --resume)");
    }
    try {
      if (line_no == 1) {
        if (j.value("kind", "") != kKind || j.value("version", 0) != kVersion)
          throw ResumeError(where + "not a tdctm compare journal of version " +
                            std::to_string(kVersion) + " (run without --resume)");
        if (j.at("identity") != identity)
          throw ResumeError(where + "written by another comparison (" +
                            difference(j.at("identity"), identity) +
                            "); resume with the same arguments, or run without --resume to "
                            "start afresh (that replaces the journal)");
        started = j.value("started", "");
      } else if (j.at("type") == "run") {
        auto r = run_of(j);
        runs[{j.at("scenario").get<std::string>(), j.at("solver").get<std::string>(),
              r.realization}] = std::move(r);
      } else if (j.at("type") == "prepare") {
        preps[{j.at("scenario").get<std::string>(), j.at("solver").get<std::string>()}] =
            summary_of(j);
      } else {
        throw std::runtime_error("unknown record type");
      }
    } catch (const ResumeError&) {
      throw;
    } catch (const std::exception& e) {
      throw ResumeError(where + "line " + std::to_string(line_no) + ": " + e.what() +
                        ": the journal is corrupted (run without --resume)");
    }
    pos = nl + 1;
    valid = pos;
  }
  if (line_no == 0 || valid == 0)
    throw ResumeError(where + "empty or torn header: nothing to resume (run without --resume)");
  // Drop the torn tail so that what is appended starts on a line of its own.
  if (valid < text.size() && ::truncate(path.c_str(), static_cast<off_t>(valid)) != 0)
    throw ResumeError(where + "cannot truncate its torn last line");
  std::FILE* f = std::fopen(path.c_str(), "ab");
  if (!f) throw ResumeError(where + "cannot open it for appending");
  std::unique_ptr<Journal> jr(new Journal(path, f));
  jr->started_ = started;
  jr->runs_ = std::move(runs);
  jr->preps_ = std::move(preps);
  return jr;
}

Journal::~Journal() {
  if (f_) std::fclose(f_);
}

void Journal::write_line(const json& j) {
  // Invalid UTF-8 (in an error message, say) is replaced rather than thrown over.
  const std::string line = j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  std::lock_guard<std::mutex> lk(m_);
  const bool ok =
      std::fwrite(line.data(), 1, line.size(), f_) == line.size() && std::fflush(f_) == 0;
  if (!ok && !warned_) {
    warned_ = true;
    std::cerr << "tdctm: warning: cannot write the journal " << path_
              << "; the comparison goes on, but an interruption now could not be resumed\n";
  }
}

void Journal::add_run(const std::string& sh, const std::string& solver, const RunRecord& r) {
  write_line(run_json(sh, solver, r));
}

void Journal::add_preparation(const std::string& sh, const std::string& solver, const Summary& s) {
  write_line(summary_json(sh, solver, s));
}

}  // namespace tdctm::harness::detail

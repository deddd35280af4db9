// The journal of a comparison (internal to the harness): one JSON line per finished run or
// preparation, appended and flushed as each ends, so an interrupted comparison (Ctrl-C,
// SIGKILL, a crash) can be resumed without redoing what was finished.
//
// Format (OUT/.partial/runs.jsonl): a header line
//   {"kind": "tdctm compare journal", "version": 1, "identity": {...}, "started": "..."}
// then lines {"type": "prepare", ...} and {"type": "run", ...} in the order they finished.
// Doubles are written in nlohmann's shortest round-trip form, so a run read back is the run
// written, bit for bit (NaN as null). A torn last line (the process died while writing it)
// is dropped on resume; a bad line before it makes the journal unusable.
#pragma once
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>

#include "tdctm/harness/compare.hpp"

namespace tdctm::harness::detail {

// (scenario hash, solver label, realization)
using RunKey = std::tuple<std::string, std::string, int>;
// (scenario hash, solver label)
using PrepKey = std::pair<std::string, std::string>;

// The JSON of a run and of a preparation, as the journal holds them (also the messages between
// MPI ranks); reading one back gives the record written, bit for bit.
nlohmann::json run_json(const std::string& scenario_hash, const std::string& solver, const RunRecord& r);
RunRecord run_of(const nlohmann::json& j);
nlohmann::json summary_json(const std::string& scenario_hash, const std::string& solver, const Summary& s);
Summary summary_of(const nlohmann::json& j);

class Journal {
 public:
  // Starts a fresh journal at path, replacing any.
  static std::unique_ptr<Journal> create(const std::string& path, const nlohmann::json& identity,
                                         const std::string& started);
  // Reads the journal at path and opens it for appending. Throws ResumeError when it is
  // missing, not a journal, corrupted, or written for another identity (the message says
  // what differs).
  static std::unique_ptr<Journal> resume(const std::string& path, const nlohmann::json& identity);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  // Thread-safe; each call writes and flushes one line. A failing write is reported once on
  // stderr and the comparison goes on (the final files do not depend on the journal).
  void add_run(const std::string& scenario_hash, const std::string& solver, const RunRecord& r);
  // The same from the run's JSON (run_json's output) as it is: no second serialisation.
  void add_run_json(const nlohmann::json& line) { write_line(line); }
  void add_preparation(const std::string& scenario_hash, const std::string& solver,
                       const Summary& s);

  const std::map<RunKey, RunRecord>& runs() const { return runs_; }
  const std::map<PrepKey, Summary>& preparations() const { return preps_; }
  const std::string& started() const { return started_; }
  const std::string& path() const { return path_; }

 private:
  Journal(std::string path, std::FILE* f) : path_(std::move(path)), f_(f) {}
  void write_line(const nlohmann::json& j);

  std::string path_;
  std::FILE* f_ = nullptr;
  std::mutex m_;
  bool warned_ = false;
  std::string started_;
  std::map<RunKey, RunRecord> runs_;
  std::map<PrepKey, Summary> preps_;
};

}  // namespace tdctm::harness::detail

#include "tdctm/util/atomic_file.hpp"

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace tdctm::util {

void write_file_atomic(const std::string& path, const std::string& content) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  if (!p.parent_path().empty()) fs::create_directories(p.parent_path());
  const fs::path tmp = p.parent_path() / ("." + p.filename().string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out << content;
    out.flush();
    if (!out) throw std::runtime_error("error writing " + tmp.string());
  }
  fs::rename(tmp, p);
}

}  // namespace tdctm::util

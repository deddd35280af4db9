// Writing a file so that a reader never sees half of it: a temporary name in the same
// folder, then a rename.
#pragma once
#include <string>

namespace tdctm::util {

// Creates the parent folders; throws std::runtime_error when the file cannot be written.
void write_file_atomic(const std::string& path, const std::string& content);

}  // namespace tdctm::util

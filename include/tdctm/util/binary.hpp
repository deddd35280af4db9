// The binary fields of tdctm's files (actor files, training checkpoints and the network
// streams inside them): little-endian values appended to a byte string, read back with bounds
// checks that name what was being read, and a file sealed by the FNV-1a checksum of every byte
// before it (util/hash.hpp). The layouts built from these pieces are in solvers/ddpg
// (agent.cpp: the network streams; trainer.cpp: the files with their identity header).
#pragma once
#include <bit>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>

#include "tdctm/util/hash.hpp"

namespace tdctm::util {

static_assert(std::endian::native == std::endian::little,
              "tdctm's binary files are little-endian, as written by this machine");

class ByteWriter {
 public:
  explicit ByteWriter(std::string& out) : out_(out) {}
  template <class T>
  void pod(const T& v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void u64(std::uint64_t v) { pod(v); }
  void i64(std::int64_t v) { pod(v); }
  void floats(const float* p, std::int64_t n) {
    out_.append(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n) * sizeof(float));
  }
  void bytes(std::string_view s) { out_.append(s.data(), s.size()); }
  // Appends the checksum of every byte written so far to out.
  void seal() { u64(fnv1a(out_.data(), out_.size())); }

 private:
  std::string& out_;
};

class ByteReader {
 public:
  // `what` names the data in errors ("DdpgAgent::load", a file's path).
  ByteReader(std::string_view data, std::string what) : data_(data), what_(std::move(what)) {}
  template <class T>
  T pod() {
    T v;
    need(sizeof(T));
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::uint64_t u64() { return pod<std::uint64_t>(); }
  std::int64_t i64() { return pod<std::int64_t>(); }
  void floats(float* p, std::int64_t n) {
    const std::size_t bytes = static_cast<std::size_t>(n) * sizeof(float);
    need(bytes);
    std::memcpy(p, data_.data() + pos_, bytes);
    pos_ += bytes;
  }
  std::string_view bytes(std::size_t n) {
    need(n);
    const auto out = data_.substr(pos_, n);
    pos_ += n;
    return out;
  }
  std::size_t remaining() const { return data_.size() - pos_; }
  std::size_t position() const { return pos_; }

 private:
  void need(std::size_t n) const {
    if (data_.size() - pos_ < n) throw std::runtime_error(what_ + ": shorter than its contents");
  }
  std::string_view data_;
  std::string what_;
  std::size_t pos_ = 0;
};

// Whether the last 8 bytes of d are the checksum (ByteWriter::seal) of the bytes before them.
inline bool sealed(std::string_view d) {
  if (d.size() < 8) return false;
  std::uint64_t stored;
  std::memcpy(&stored, d.data() + d.size() - 8, 8);
  return fnv1a(d.data(), d.size() - 8) == stored;
}

}  // namespace tdctm::util

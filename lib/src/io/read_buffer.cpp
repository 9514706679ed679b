#include "unveil/io/read_buffer.hpp"

#include <sys/mman.h>

#include <cstdlib>
#include <string>
#include <utility>

#include "unveil/core/error.hpp"

namespace unveil {

namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;
}

ReadBuffer::~ReadBuffer() { std::free(data_); }

ReadBuffer::ReadBuffer(ReadBuffer&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)), capacity_(std::exchange(other.capacity_, 0)) {}

ReadBuffer& ReadBuffer::operator=(ReadBuffer&& other) noexcept {
  if (this != &other) {
    std::free(data_);
    data_ = std::exchange(other.data_, nullptr);
    capacity_ = std::exchange(other.capacity_, 0);
  }
  return *this;
}

unsigned char* ReadBuffer::reserve(std::size_t size) {
  if (size <= capacity_ && data_) return data_;
  const std::size_t cap = (size + kHugePage - 1) / kHugePage * kHugePage;
  void* p = nullptr;
  if (cap == 0 || ::posix_memalign(&p, kHugePage, cap) != 0)
    throw Error("cannot reserve " + std::to_string(size) + " bytes to read a message into");
#ifdef MADV_HUGEPAGE
  (void)::madvise(p, cap, MADV_HUGEPAGE);  // best effort: without it, 4 KiB pages
#endif
  std::free(data_);
  data_ = static_cast<unsigned char*>(p);
  capacity_ = cap;
  return data_;
}

}  // namespace unveil

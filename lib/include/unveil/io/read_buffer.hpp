/// @file
/// A buffer that large messages of a recording are read into, kept from message to message.
#pragma once
#include <cstddef>

namespace unveil {

/// Memory for the bytes of one large message, reused from message to message: a frame's read then
/// writes to pages already mapped. Aligned to 2 MiB and offered to the kernel for transparent huge
/// pages (madvise), so that the pipeline's pass over a full frame takes few TLB misses. Movable,
/// not copyable.
class ReadBuffer {
 public:
  ReadBuffer() = default;
  ~ReadBuffer();
  /// Takes the memory of `other`, which is left with none.
  ReadBuffer(ReadBuffer&& other) noexcept;
  /// Frees this buffer's memory and takes that of `other`, which is left with none.
  ReadBuffer& operator=(ReadBuffer&& other) noexcept;
  ReadBuffer(const ReadBuffer&) = delete;
  ReadBuffer& operator=(const ReadBuffer&) = delete;

  /// At least `size` bytes; the earlier contents are lost when it grows. Throws Error when the
  /// memory cannot be had.
  unsigned char* reserve(std::size_t size);
  /// The bytes reserved so far.
  std::size_t capacity() const { return capacity_; }

 private:
  unsigned char* data_ = nullptr;
  std::size_t capacity_ = 0;
};

}  // namespace unveil

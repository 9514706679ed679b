// A file mapped read-only, for the recording readers (io/mcap, io/rosbag1): they index the whole
// file and hand out views into it.
#pragma once
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "unveil/core/error.hpp"

namespace unveil::io_detail {

/// The bytes of a mapped file; `data` is nullptr for an empty file (nothing mapped).
struct FileMap {
  const unsigned char* data = nullptr;
  std::size_t size = 0;
};

/// Maps `path` read-only; throws Error naming the file when it cannot be opened, is not a regular
/// file or cannot be mapped.
inline FileMap map_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw Error(path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw Error(path + ": not a regular file");
  }
  FileMap m;
  m.size = static_cast<std::size_t>(st.st_size);
  if (m.size > 0) {
    void* p = ::mmap(nullptr, m.size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      const int err = errno;
      ::close(fd);
      throw Error(path + ": cannot map: " + std::strerror(err));
    }
    m.data = static_cast<const unsigned char*>(p);
  }
  ::close(fd);
  return m;
}

/// Unmaps what map_file() mapped.
inline void unmap_file(const FileMap& m) {
  if (m.data) ::munmap(const_cast<unsigned char*>(m.data), m.size);
}

}  // namespace unveil::io_detail

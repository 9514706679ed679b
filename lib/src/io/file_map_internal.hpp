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
  int fd = -1;  ///< the open file, when map_file() was asked to keep it
};

/// Maps `path` read-only, and with `keep_open` keeps its descriptor for pread; throws Error naming
/// the file when it cannot be opened, is not a regular file or cannot be mapped.
inline FileMap map_file(const std::string& path, bool keep_open = false) {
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
#ifdef MADV_HUGEPAGE
    // Best effort: pages read in from the disk for this map come in 2 MiB folios, which the map
    // then holds in large pages (a recording's message is megabytes, read front to back).
    (void)::madvise(p, m.size, MADV_HUGEPAGE);
#endif
  }
  if (keep_open) m.fd = fd;
  else ::close(fd);
  return m;
}

/// Unmaps what map_file() mapped, and closes the descriptor it kept.
inline void unmap_file(const FileMap& m) {
  if (m.data) ::munmap(const_cast<unsigned char*>(m.data), m.size);
  if (m.fd >= 0) ::close(m.fd);
}

}  // namespace unveil::io_detail

#pragma once
// Internal: large arrays of the subdivision levels (tens of MB at level 3)
// are first touched right after allocation, and with 4 KiB pages the kernel's
// page faults cost more than filling them. On Linux these helpers ask for
// transparent huge pages (madvise) on the allocation before it is touched;
// elsewhere they only reserve.
#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace headforge::subdiv::detail {

inline void advise_huge_pages(const void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
  if (bytes < kHuge) return;
  const std::uintptr_t b = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t e = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (e > b) madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);
#endif
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  // Prefault the whole range in one call: under virtualisation every page
  // fault is a trap to the hypervisor, and first-touch faults of a level's
  // arrays cost several times the subdivision itself.
  constexpr std::uintptr_t kPage = 4096;
  const std::uintptr_t pb = (reinterpret_cast<std::uintptr_t>(data) + kPage - 1) & ~(kPage - 1);
  const std::uintptr_t pe = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kPage - 1);
  if (pe > pb) madvise(reinterpret_cast<void*>(pb), pe - pb, MADV_POPULATE_WRITE);
#endif
#if !defined(__linux__)
  (void)data;
  (void)bytes;
#endif
}

/// v.resize(n) with huge pages requested before the elements are written.
template <class T>
void resize_large(std::vector<T>& v, std::size_t n) {
  if (v.capacity() < n) {
    std::vector<T> fresh;
    fresh.reserve(n);
    advise_huge_pages(fresh.data(), n * sizeof(T));
    v.swap(fresh);
    v.clear();
  }
  v.resize(n);
}

template <class T>
void assign_large(std::vector<T>& v, std::size_t n, const T& value) {
  resize_large(v, n);
  std::fill(v.begin(), v.end(), value);
}

/// Resizes an Eigen matrix (uninitialised storage) and advises huge pages.
template <class M>
void resize_large(M& m, Eigen::Index rows, Eigen::Index cols) {
  m.resize(rows, cols);
  advise_huge_pages(m.data(), static_cast<std::size_t>(m.size()) * sizeof(typename M::Scalar));
}

}  // namespace headforge::subdiv::detail

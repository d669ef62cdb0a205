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
#include <cstdlib>
#include <new>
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

/// A block of uninitialised bytes, prefaulted. From 1 MiB on it is 2 MiB
/// aligned and rounded up to whole 2 MiB pages with transparent huge pages
/// requested for all of it, so that first touch costs one fault per 2 MiB
/// instead of one per 4 KiB (advise_huge_pages on an unaligned allocation
/// only reaches its aligned interior).
class HugeBlock {
 public:
  HugeBlock() = default;
  explicit HugeBlock(std::size_t bytes) {
    constexpr std::size_t kHuge = std::size_t(2) << 20;
    if (bytes >= kHuge / 2) {
      const std::size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
      data_ = static_cast<char*>(std::aligned_alloc(kHuge, rounded));
      if (data_ == nullptr) throw std::bad_alloc();
      advise_huge_pages(data_, rounded);
    } else if (bytes > 0) {
      data_ = static_cast<char*>(std::malloc(bytes));
      if (data_ == nullptr) throw std::bad_alloc();
      advise_huge_pages(data_, bytes);
    }
  }
  HugeBlock(const HugeBlock&) = delete;
  HugeBlock& operator=(const HugeBlock&) = delete;
  HugeBlock(HugeBlock&& o) noexcept : data_(o.data_) { o.data_ = nullptr; }
  HugeBlock& operator=(HugeBlock&& o) noexcept {
    std::swap(data_, o.data_);
    return *this;
  }
  ~HugeBlock() { std::free(data_); }
  char* data() const { return data_; }

 private:
  char* data_ = nullptr;
};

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

// File: core/segmentation/scratch_pool.h (internal to core/segmentation)
//
// Scratch memory kept between calls: fresh memory costs a page fault per
// 4 KiB (~12 us each on the VMs this runs on), several milliseconds per
// 640x480 buffer, so the graph builders and the FH passes take their
// temporaries from a pool and give them back. At most kMaxPooled sets are
// kept (one per concurrent worker, by default; a user that holds more at once
// says how many); the rest are freed. Thread-safe. Scratch
// never influences results: every user overwrites what it reads.
//
//   ScratchPool<Scratch>& pool = ScratchPool<Scratch>::Global();
//   std::vector<std::unique_ptr<RunScratch>> s = pool.Take(workers);
//   ...
//   pool.Give(std::move(s));

#ifndef DISCERN_CORE_SEGMENTATION_SCRATCH_POOL_H_
#define DISCERN_CORE_SEGMENTATION_SCRATCH_POOL_H_

#include <cstddef>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace discern::segmentation {

template <typename T, size_t kMaxPooled = 4>
class ScratchPool {
 public:
  // The process-wide pool of T (never destroyed, so workers may give back
  // scratch during shutdown).
  static ScratchPool& Global() {
    static ScratchPool* pool = new ScratchPool;
    return *pool;
  }

  // `count` sets, pooled ones first, new (default-constructed) ones for the
  // rest.
  std::vector<std::unique_ptr<T>> Take(int count) {
    std::vector<std::unique_ptr<T>> out;
    {
      std::lock_guard<std::mutex> lock(mu_);
      while (static_cast<int>(out.size()) < count && !free_.empty()) {
        out.push_back(std::move(free_.back()));
        free_.pop_back();
      }
    }
    while (static_cast<int>(out.size()) < count)
      out.push_back(std::make_unique<T>());
    return out;
  }
  std::unique_ptr<T> Take() { return std::move(Take(1).front()); }

  // Keeps up to kMaxPooled sets for the next Take; frees the others.
  void Give(std::vector<std::unique_ptr<T>> scratch) {
    std::lock_guard<std::mutex> lock(mu_);
    for (std::unique_ptr<T>& s : scratch) {
      if (s != nullptr && free_.size() < kMaxPooled)
        free_.push_back(std::move(s));
    }
  }
  void Give(std::unique_ptr<T> scratch) {
    std::vector<std::unique_ptr<T>> one;
    one.push_back(std::move(scratch));
    Give(std::move(one));
  }

 private:
  std::mutex mu_;
  std::vector<std::unique_ptr<T>> free_;
};

}  // namespace discern::segmentation

#endif  // DISCERN_CORE_SEGMENTATION_SCRATCH_POOL_H_

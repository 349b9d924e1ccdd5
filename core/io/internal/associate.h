// File: core/io/internal/associate.h
//
// Colour-depth pairing shared by the sequence layouts (sequence.cc) and the
// robot recordings (bag_sequence.cc).

#ifndef DISCERN_CORE_IO_INTERNAL_ASSOCIATE_H_
#define DISCERN_CORE_IO_INTERNAL_ASSOCIATE_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace discern::io::internal {

struct Stamped {
  int64_t ns = 0;
  std::string path;  // or any other name of the stamped item
};

// Greedy one-to-one association by increasing time difference, pairs at most
// `max_ns` apart (TUM's associate.py). `b` sorted by time. Returns index pairs
// in the order of `a`.
std::vector<std::pair<size_t, size_t>> Associate(const std::vector<Stamped>& a,
                                                 const std::vector<Stamped>& b,
                                                 int64_t max_ns);

}  // namespace discern::io::internal

#endif  // DISCERN_CORE_IO_INTERNAL_ASSOCIATE_H_

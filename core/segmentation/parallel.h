// File: core/segmentation/parallel.h
//
// The structure-discovery stages' names for the deterministic parallel-for of
// core/common/parallel.h (ParallelFor, ParallelForWorkers, WorkerCount,
// ResolveThreadCount): task i always writes its own output slot, so results do
// not depend on the number of threads.

#ifndef DISCERN_CORE_SEGMENTATION_PARALLEL_H_
#define DISCERN_CORE_SEGMENTATION_PARALLEL_H_

#include "core/common/parallel.h"

namespace discern::segmentation {

using ::discern::ParallelFor;
using ::discern::ParallelForWorkers;
using ::discern::ResolveThreadCount;
using ::discern::WorkerCount;

}  // namespace discern::segmentation

#endif  // DISCERN_CORE_SEGMENTATION_PARALLEL_H_

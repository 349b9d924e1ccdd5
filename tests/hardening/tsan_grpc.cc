// ThreadSanitizer support for scripts/sanitize.sh tsan (docs/hardening.md):
// the happens-before edges that Debian's uninstrumented gRPC makes but TSan
// cannot see.
//
// gRPC hands a batch of operations (a message to write, a buffer to read into,
// the status of Finish) from the thread that starts it to the thread that runs
// its completion; the hand-over is synchronised inside libgrpc (atomics and
// absl::Mutex of an uninstrumented library), so TSan reports every access of
// gRPC's inline header code (CallOpSet::FinalizeResult, the interceptor
// batch methods) and of the messages and reactors on both sides as a race.
// This file models exactly gRPC's documented ordering, per operation, and
// nothing more:
//
//  1. grpc_call_start_batch / grpc_server_request_(registered_)call(tag):
//     __tsan_release(tag) before the real call: what the starting thread did
//     happens before the completion of that batch.
//  2. The completion: for a completion queue, grpc_completion_queue_next /
//     _pluck acquire the returned tag. For the callback API the tag is a
//     grpc_completion_queue_functor that libgrpc runs through its functor_run
//     pointer; the first start of a functor replaces that pointer by a
//     trampoline that does __tsan_acquire(functor) and calls the original.
//  3. ServerCallbackCall::ScheduleOnDone(inline_ondone): gRPC runs the
//     reactor's OnDone after every other reaction has returned; the last of
//     them (an instrumented acq_rel counter in the header code) either calls
//     OnDone itself or posts it to gRPC's executor thread, a hand-over TSan
//     cannot see. Here it is always run inline, on the thread that made the
//     last reaction (the path gRPC takes for its own inlineable reactors), so
//     TSan sees OnDone ordered after every reaction.
//  4. ServerCallbackCall::CallOnCancel(reactor): the same for OnCancel. gRPC
//     calls it once, from whichever of the two conditions (the method handler
//     has set up the reactor; the call's CompletionOp saw the cancellation) is
//     met last: UnblockCancellation() is an acq_rel fetch_sub in the header
//     code (grpcpp/support/server_callback.h), so TSan already orders that
//     thread after both. gRPC's src/cpp/server/server_callback.cc then runs
//     `reactor->OnCancel()` inline if the reactor is InternalInlineable(),
//     else Ref()s the call, posts a closure running OnCancel then MaybeDone()
//     to grpc_core::Executor and returns (the post is the invisible hand-over;
//     the Ref keeps OnDone after OnCancel). Here OnCancel is always run inline
//     (gRPC's own path for inlineable reactors; OnDone still follows it, since
//     the caller holds its own reference of the call until it returns). The
//     acquire on the counter (below) orders the handler's set-up of the
//     reactor before OnCancel only where the handler's count-down is
//     instrumented: the method handlers of generated services are template
//     code compiled into the service's binary (discern's are); a generic
//     service's handler is compiled into libgrpc++, where TSan sees neither.
//  5. The request of a callback-API call: libgrpc++ does not start it with
//     grpc_server_request_*call; it registers an allocator
//     (grpc_core::Server::SetRegisteredMethodAllocator /
//     SetBatchMethodAllocator, src/cpp/server/server_cc.cc) that libgrpc calls,
//     on whichever thread polls the incoming call in, to construct a
//     Server::CallbackRequest (context, interceptor state with std::function
//     members, the call's handler data); libgrpc then completes that request's
//     tag (a functor) on the callback completion queue, maybe on another
//     thread. The allocator is wrapped: its returned tag is released and routed
//     through the trampoline of 2, exactly as if the request had been started
//     by the grpc_server_request_*call of 1, so what the allocator constructed
//     happens before the tag's completion (and, through the call's later
//     batches, before the request's destruction after OnDone). The wrapper
//     itself is released when registered and acquired, keyed by its own
//     address, each time libgrpc calls it (libgrpc publishes the registered
//     allocators to its polling threads in grpc_server_start).
//
// A cost of running OnDone / OnCancel inline: TSan sees them ordered before
// whatever the thread that ran them does next, which in production runs
// concurrently with them on the executor. Races of OnDone / OnCancel with the
// work of any other thread (workers, the other pollers, the client) are
// still judged.
//
// Every edge is keyed by one operation's object (its tag, its reactor, the
// registered allocator), never by a global object, so discern's own
// unsynchronised accesses in reactors, workers and callbacks are still
// reported: tests/hardening/tsan_grpc_race.cc proves it for a reaction run by
// gRPC (OnReadDone) and for OnCancel run inline here.
//
// The functions are defined in the executable under libgrpc's / libgrpc++'s
// own names and exported (-Wl,--export-dynamic-symbol, scripts/sanitize.sh),
// so the calls libgrpc++ makes into libgrpc (the header code reaches
// grpc_call_start_batch through grpc::CoreCodegen in libgrpc++) resolve here
// first; each finds the real function with dlsym(RTLD_NEXT). Executables
// without gRPC carry the definitions unused.

#include <dlfcn.h>
#include <grpc/grpc.h>
#include <grpcpp/support/server_callback.h>
#include <sanitizer/tsan_interface.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <utility>
#include <vector>

namespace {

template <typename Fn>
Fn Real(const char* name) {
  void* f = dlsym(RTLD_NEXT, name);
  if (f == nullptr) {
    std::fprintf(stderr, "tsan_grpc: %s not found after the executable\n",
                 name);
    std::abort();
  }
  return reinterpret_cast<Fn>(f);
}

// The executable mappings (r-xp) of the process, read once. A functor tag's
// first word is its functor_run, a function of the executable or of libgrpc++
// (code); a completion-queue tag of the C++ API is a CallOpSet whose first word
// is its vtable pointer (read-only data), so the two are told apart by where
// the first word points.
struct CodeRanges {
  std::vector<std::pair<uintptr_t, uintptr_t>> ranges;
  CodeRanges() {
    FILE* maps = std::fopen("/proc/self/maps", "r");
    if (maps == nullptr) return;
    char line[4096];
    while (std::fgets(line, sizeof line, maps) != nullptr) {
      unsigned long lo = 0, hi = 0;
      char perms[8] = {};
      if (std::sscanf(line, "%lx-%lx %7s", &lo, &hi, perms) == 3 &&
          perms[2] == 'x')
        ranges.emplace_back(lo, hi);
    }
    std::fclose(maps);
  }
  bool Contains(uintptr_t p) const {
    for (const auto& [lo, hi] : ranges)
      if (p >= lo && p < hi) return true;
    return false;
  }
};
const CodeRanges& Code() {
  static const CodeRanges* code = new CodeRanges;
  return *code;
}

using FunctorRun = void (*)(grpc_completion_queue_functor*, int);

// The original functor_run functions seen so far, one trampoline per slot
// (there are a handful: CallbackWithSuccessTag / CallbackWithStatusTag /
// CallbackCallTag::StaticRun of the executable and of libgrpc++). Slots are
// written once; relaxed atomics, so the table makes no happens-before edge of
// its own.
constexpr int kSlots = 16;
std::atomic<FunctorRun> g_original[kSlots];

template <int k>
void Trampoline(grpc_completion_queue_functor* functor, int ok) {
  __tsan_acquire(functor);
  g_original[k].load(std::memory_order_relaxed)(functor, ok);
}
template <int... k>
constexpr std::array<FunctorRun, sizeof...(k)> MakeTrampolines(
    std::integer_sequence<int, k...>) {
  return {&Trampoline<k>...};
}
constexpr auto kTrampolines =
    MakeTrampolines(std::make_integer_sequence<int, kSlots>());

// The slot of `run` (a trampoline's own slot if it is one), or -1 when full.
int SlotOf(FunctorRun run) {
  for (int k = 0; k < kSlots; ++k)
    if (kTrampolines[k] == run) return k;
  for (int k = 0; k < kSlots; ++k) {
    FunctorRun seen = g_original[k].load(std::memory_order_relaxed);
    if (seen == run) return k;
    if (seen == nullptr && (g_original[k].compare_exchange_strong(
                                seen, run, std::memory_order_relaxed) ||
                            seen == run))
      return k;
  }
  return -1;
}

// Releases `tag` and, if it is a callback functor, routes its completion
// through the acquiring trampoline.
void StartOf(void* tag) {
  if (tag == nullptr) return;
  __tsan_release(tag);
  const auto address = reinterpret_cast<uintptr_t>(tag);
  if (address < 4096 || address % alignof(void*) != 0) return;  // a value tag
  auto* functor = static_cast<grpc_completion_queue_functor*>(tag);
  auto* slot =
      reinterpret_cast<std::atomic<FunctorRun>*>(&functor->functor_run);
  const FunctorRun run = slot->load(std::memory_order_relaxed);
  if (!Code().Contains(reinterpret_cast<uintptr_t>(run))) return;
  const int k = SlotOf(run);
  if (k < 0) {
    std::fprintf(stderr, "tsan_grpc: more than %d functor kinds\n", kSlots);
    std::abort();
  }
  if (run != kTrampolines[k])
    slot->store(kTrampolines[k], std::memory_order_relaxed);
}

}  // namespace

// libgrpc's allocator types (src/core/lib/surface/server.h of gRPC 1.51; not
// installed). The layouts are checked against libgrpc++'s allocator lambdas,
// which write the 6 (registered) pointers of the result; `tag` is the first
// member of both.
namespace grpc_core {
class Server {
 public:
  struct BatchCallAllocation {
    void* tag;
    grpc_call** call;
    grpc_metadata_array* initial_metadata;
    grpc_call_details* details;
    grpc_completion_queue* cq;
  };
  struct RegisteredCallAllocation {
    void* tag;
    grpc_call** call;
    grpc_metadata_array* initial_metadata;
    gpr_timespec* deadline;
    grpc_byte_buffer** optional_payload;
    grpc_completion_queue* cq;
  };
  void SetBatchMethodAllocator(grpc_completion_queue* cq,
                               std::function<BatchCallAllocation()> allocator);
  void SetRegisteredMethodAllocator(
      grpc_completion_queue* cq, void* method_tag,
      std::function<RegisteredCallAllocation()> allocator);
};

// Edge 5 (the top of the file): each request the allocator constructs is
// released under its own tag, and its completion acquires it. The wrapper is
// itself handed from the registering thread to the polling threads inside
// libgrpc (grpc_server_start publishes the registered methods under its own
// locks), so it is released once constructed and acquired, keyed by its own
// address, when libgrpc calls it: the registration happens before each call of
// the allocator it registered. std::function keeps a wrapper of this size on
// the heap, so moving the std::function (libgrpc stores it) does not move it.
template <typename Allocation>
struct AllocatorWrapper {
  std::function<Allocation()> allocator;
  Allocation operator()() {
    __tsan_acquire(this);
    Allocation result = allocator();
    StartOf(result.tag);
    return result;
  }
};

template <typename Allocation>
std::function<Allocation()> Wrapped(std::function<Allocation()> allocator) {
  std::function<Allocation()> wrapped =
      AllocatorWrapper<Allocation>{std::move(allocator)};
  __tsan_release(wrapped.template target<AllocatorWrapper<Allocation>>());
  return wrapped;
}

void Server::SetBatchMethodAllocator(
    grpc_completion_queue* cq, std::function<BatchCallAllocation()> allocator) {
  using Fn = void (*)(Server*, grpc_completion_queue*,
                      std::function<BatchCallAllocation()>);
  static const auto real = Real<Fn>(
      "_ZN9grpc_core6Server23SetBatchMethodAllocatorEP21grpc_completion_"
      "queueSt8functionIFNS0_19BatchCallAllocationEvEE");
  real(this, cq, Wrapped(std::move(allocator)));
}

void Server::SetRegisteredMethodAllocator(
    grpc_completion_queue* cq, void* method_tag,
    std::function<RegisteredCallAllocation()> allocator) {
  using Fn = void (*)(Server*, grpc_completion_queue*, void*,
                      std::function<RegisteredCallAllocation()>);
  static const auto real = Real<Fn>(
      "_ZN9grpc_core6Server28SetRegisteredMethodAllocatorEP21grpc_"
      "completion_queuePvSt8functionIFNS0_24RegisteredCallAllocationEvEE");
  real(this, cq, method_tag, Wrapped(std::move(allocator)));
}
}  // namespace grpc_core

extern "C" {

grpc_call_error grpc_call_start_batch(grpc_call* call, const grpc_op* ops,
                                      size_t nops, void* tag, void* reserved) {
  static const auto real =
      Real<grpc_call_error (*)(grpc_call*, const grpc_op*, size_t, void*,
                               void*)>("grpc_call_start_batch");
  StartOf(tag);
  return real(call, ops, nops, tag, reserved);
}

grpc_call_error grpc_server_request_call(
    grpc_server* server, grpc_call** call, grpc_call_details* details,
    grpc_metadata_array* request_metadata,
    grpc_completion_queue* cq_bound_to_call,
    grpc_completion_queue* cq_for_notification, void* tag) {
  static const auto real = Real<grpc_call_error (*)(
      grpc_server*, grpc_call**, grpc_call_details*, grpc_metadata_array*,
      grpc_completion_queue*, grpc_completion_queue*, void*)>(
      "grpc_server_request_call");
  StartOf(tag);
  return real(server, call, details, request_metadata, cq_bound_to_call,
              cq_for_notification, tag);
}

grpc_call_error grpc_server_request_registered_call(
    grpc_server* server, void* registered_method, grpc_call** call,
    gpr_timespec* deadline, grpc_metadata_array* request_metadata,
    grpc_byte_buffer** optional_payload,
    grpc_completion_queue* cq_bound_to_call,
    grpc_completion_queue* cq_for_notification, void* tag) {
  static const auto real = Real<grpc_call_error (*)(
      grpc_server*, void*, grpc_call**, gpr_timespec*, grpc_metadata_array*,
      grpc_byte_buffer**, grpc_completion_queue*, grpc_completion_queue*,
      void*)>("grpc_server_request_registered_call");
  StartOf(tag);
  return real(server, registered_method, call, deadline, request_metadata,
              optional_payload, cq_bound_to_call, cq_for_notification, tag);
}

grpc_event grpc_completion_queue_next(grpc_completion_queue* cq,
                                      gpr_timespec deadline, void* reserved) {
  static const auto real =
      Real<grpc_event (*)(grpc_completion_queue*, gpr_timespec, void*)>(
          "grpc_completion_queue_next");
  const grpc_event event = real(cq, deadline, reserved);
  if (event.type == GRPC_OP_COMPLETE) __tsan_acquire(event.tag);
  return event;
}

grpc_event grpc_completion_queue_pluck(grpc_completion_queue* cq, void* tag,
                                       gpr_timespec deadline, void* reserved) {
  static const auto real =
      Real<grpc_event (*)(grpc_completion_queue*, void*, gpr_timespec, void*)>(
          "grpc_completion_queue_pluck");
  const grpc_event event = real(cq, tag, deadline, reserved);
  if (event.type == GRPC_OP_COMPLETE) __tsan_acquire(event.tag);
  return event;
}

// grpc::internal::ServerCallbackCall::ScheduleOnDone(bool) (libgrpc++): always
// inline (see the top of the file).
void _ZN4grpc8internal18ServerCallbackCall14ScheduleOnDoneEb(void* self, bool) {
  static const auto real = Real<void (*)(void*, bool)>(
      "_ZN4grpc8internal18ServerCallbackCall14ScheduleOnDoneEb");
  real(self, true);
}

// grpc::internal::ServerCallbackCall::CallOnCancel(ServerReactor*)
// (libgrpc++): always inline (edge 4, the top of the file), as gRPC does for an
// InternalInlineable() reactor.
//
// gRPC calls OnCancel once two conditions met, counted down in
// ServerCallbackCall::on_cancel_conditions_remaining_ (the first data member,
// after the vtable pointer): the thread that built the reactor counts down in
// header code (instrumented: TSan sees a release there), the CompletionOp in
// libgrpc++ (not instrumented). The acquire on the counter's address is that
// hand-over: without it TSan reported the reactor's construction against
// OnCancel's virtual call (ServiceTest.CancellingAStreamEndsItOnTheServer, one
// rehearsal in five).
void _ZN4grpc8internal18ServerCallbackCall12CallOnCancelEPNS0_13ServerReactorE(
    void* self, grpc::internal::ServerReactor* reactor) {
  __tsan_acquire(static_cast<char*>(self) + sizeof(void*));
  reactor->OnCancel();
}

}  // extern "C"

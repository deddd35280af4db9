#include "tdctm/harness/mpi.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>

#ifdef TDCTM_HAVE_MPI
#include <mpi.h>
#endif

namespace tdctm::harness {

namespace {
int g_rank = 0, g_size = 1;
bool g_started = false;
[[maybe_unused]] bool g_threads_ok = true;  // MPI calls from any thread, one at a time (MPI_THREAD_SERIALIZED)

// Local threads only: the single-process farm.
void farm_local(const std::vector<int>& units, int threads, const detail::FarmWork& work,
                const detail::FarmDone& done, const std::function<bool()>& stop,
                std::atomic<size_t>& next, std::mutex& done_m) {
  auto worker = [&](int slot) {
    for (size_t t; !stop() && (t = next.fetch_add(1)) < units.size();) {
      auto r = work(units[t], slot);
      if (stop()) break;
      std::lock_guard<std::mutex> lock(done_m);
      done(units[t], 0, r);
    }
  };
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(std::max<size_t>(1, units.size()))));
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& t : pool) t.join();
}
}  // namespace

namespace mpi {

bool built() {
#ifdef TDCTM_HAVE_MPI
  return true;
#else
  return false;
#endif
}

void init(int* argc, char*** argv) {
#ifdef TDCTM_HAVE_MPI
  // Only under a launcher: a plain run of an MPI build stays a plain process (no singleton
  // MPI start-up, no network probing).
  const char* vars[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "SLURM_STEP_NUM_TASKS"};
  bool launched = false;
  for (const char* v : vars) launched = launched || std::getenv(v) != nullptr;
  if (!launched || g_started) return;
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
  g_started = true;
  g_threads_ok = provided >= MPI_THREAD_SERIALIZED;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  // A rank that disagrees with the launcher's means MPI_* bound to another library's stubs
  // (MUMPS has some): refuse rather than run every rank as rank 0.
  for (const char* v : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"})
    if (const char* e = std::getenv(v); e && std::atoi(e) != g_rank) {
      std::fprintf(stderr,
                   "tdctm: internal error: MPI says rank %d, the launcher (%s) says %s: MPI "
                   "calls resolve to another library than OpenMPI (link order)\n",
                   g_rank, v, e);
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
#else
  (void)argc;
  (void)argv;
#endif
}

void finalize() {
#ifdef TDCTM_HAVE_MPI
  if (g_started) {
    int done = 0;
    MPI_Finalized(&done);
    if (!done) MPI_Finalize();
    g_started = false;
  }
#endif
}

void abort(int code) {
#ifdef TDCTM_HAVE_MPI
  if (g_started && g_size > 1) MPI_Abort(MPI_COMM_WORLD, code);
#else
  (void)code;
#endif
}

int rank() { return g_rank; }
int size() { return g_size; }

}  // namespace mpi

namespace detail {

#ifdef TDCTM_HAVE_MPI
namespace {
// Tags: one per farm phase, so that a rank already asking for the next phase's units is not
// answered by the coordinator of the current one. (MPI guarantees tags up to 32767.)
int tag_of(int phase) { return phase % 32000; }

void send_text(const std::string& s, int to, int tag) {
  MPI_Send(s.data(), static_cast<int>(s.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD);
}

// Waiting without spinning: OpenMPI's blocking calls poll at full speed, which would take a
// core from the work on rank 0 (its coordinator waits most of the time). A 200 us nap between
// tests costs nothing against units of milliseconds to hours.
void nap() { std::this_thread::sleep_for(std::chrono::microseconds(200)); }

void wait_for(MPI_Request* req) {
  for (int done = 0;;) {
    MPI_Test(req, &done, MPI_STATUS_IGNORE);
    if (done) return;
    nap();
  }
}

std::string recv_text(int from, int tag, int* source) {
  MPI_Status st;
  for (int flag = 0; !flag;) {
    MPI_Iprobe(from, tag, MPI_COMM_WORLD, &flag, &st);
    if (!flag) nap();
  }
  int len = 0;
  MPI_Get_count(&st, MPI_CHAR, &len);
  std::string s(static_cast<size_t>(len), '\0');
  MPI_Recv(s.data(), len, MPI_CHAR, st.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  if (source) *source = st.MPI_SOURCE;
  return s;
}
}  // namespace
#endif

void farm(int phase, const std::vector<int>& units, int threads, const FarmWork& work,
          const FarmDone& done, const std::function<bool()>& stop) {
  std::atomic<size_t> next{0};
  std::mutex done_m;
#ifdef TDCTM_HAVE_MPI
  if (g_size > 1) {
    const int tag = tag_of(phase);
    if (!g_threads_ok) threads = 1;
    if (g_rank == 0) {
      // Rank 0: its own workers in threads; this thread answers the other ranks. A request
      // carries the asker's last result (if any) and gets the next unit, or -1.
      std::thread local([&] { farm_local(units, threads, work, done, stop, next, done_m); });
      int finished = 0;
      while (finished < g_size - 1) {
        int src = 0;
        const auto m = nlohmann::json::parse(recv_text(MPI_ANY_SOURCE, tag, &src));
        if (m.at("kind") == "finished") {
          ++finished;
          continue;
        }
        if (m.contains("result")) {
          std::lock_guard<std::mutex> lock(done_m);
          done(m.at("unit").get<int>(), src, m.at("result"));
        }
        int grant = -1;
        if (!stop())
          if (const size_t t = next.fetch_add(1); t < units.size()) grant = units[t];
        MPI_Send(&grant, 1, MPI_INT, src, tag, MPI_COMM_WORLD);
      }
      local.join();
      return;
    }
    // Another rank: `threads` workers, each asking rank 0 for units (one MPI exchange at a time).
    std::mutex mpi_m;
    auto worker = [&](int slot) {
      nlohmann::json last;
      int last_unit = -1;
      for (;;) {
        nlohmann::json req = {{"kind", "request"}};
        if (last_unit >= 0) req["unit"] = last_unit, req["result"] = std::move(last);
        int grant = -1;
        {
          std::lock_guard<std::mutex> lock(mpi_m);
          send_text(req.dump(), 0, tag);
          MPI_Request rq;
          MPI_Irecv(&grant, 1, MPI_INT, 0, tag, MPI_COMM_WORLD, &rq);
          wait_for(&rq);
        }
        last_unit = -1;
        if (grant < 0 || stop()) break;
        last = work(grant, slot);
        if (stop()) break;  // possibly cut short: dropped, done again on resume
        last_unit = grant;
      }
    };
    const int n = std::max(1, threads);
    std::vector<std::thread> pool;
    for (int t = 1; t < n; ++t) pool.emplace_back(worker, t);
    worker(0);
    for (auto& t : pool) t.join();
    std::lock_guard<std::mutex> lock(mpi_m);
    send_text(nlohmann::json{{"kind", "finished"}}.dump(), 0, tag);
    return;
  }
#else
  (void)phase;
#endif
  farm_local(units, threads, work, done, stop, next, done_m);
}

nlohmann::json broadcast(const nlohmann::json& from_rank0) {
#ifdef TDCTM_HAVE_MPI
  if (g_size > 1) {
    std::string s = g_rank == 0 ? from_rank0.dump() : std::string();
    long long len = static_cast<long long>(s.size());
    MPI_Request rq;
    MPI_Ibcast(&len, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD, &rq);
    wait_for(&rq);  // (the other ranks may wait here while rank 0 writes files: no spinning)
    s.resize(static_cast<size_t>(len));
    MPI_Ibcast(s.data(), static_cast<int>(len), MPI_CHAR, 0, MPI_COMM_WORLD, &rq);
    wait_for(&rq);
    return g_rank == 0 ? from_rank0 : nlohmann::json::parse(s);
  }
#endif
  return from_rank0;
}

}  // namespace detail

}  // namespace tdctm::harness

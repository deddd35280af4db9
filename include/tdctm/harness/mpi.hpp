// MPI for sweeps past one machine. Built when Debian's OpenMPI is found (CMake option
// TDCTM_MPI); a plain build has the same functions, as a single process. Under `mpirun -n N`
// (or srun), `tdctm compare` hands its work units (preparations, then runs) out over the ranks
// dynamically and rank 0 gathers them and writes every file (harness/compare.cpp); every other
// command runs on rank 0 alone.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tdctm::harness::mpi {

// Starts MPI when this build has it and the process was started by an MPI launcher (its
// environment says so: OpenMPI, PMI, PMIx or Slurm); otherwise a no-op (a single process,
// also for a plain `tdctm compare` of an MPI build). Call once, first thing in main.
void init(int* argc, char*** argv);
// Ends MPI (if started); idempotent.
void finalize();
// Ends every rank at once (MPI_Abort) after an internal error, so that none waits forever for
// a rank that is gone; returns normally without MPI.
void abort(int code);

bool built();  // compiled with MPI
int rank();    // 0 without MPI
int size();    // 1 without MPI

}  // namespace tdctm::harness::mpi

namespace tdctm::harness::detail {

// Runs a unit on this rank (in one of `threads` worker threads, slot = its index) and returns
// its result.
using FarmWork = std::function<nlohmann::json(int unit, int slot)>;
// Takes a unit's result on rank 0 (the rank that did it); calls are serialised.
using FarmDone = std::function<void(int unit, int rank, const nlohmann::json& result)>;

// A task farm over every rank: rank 0 holds the list of units and hands them out one at a
// time to whichever worker asks next (its own threads included), so that a slow unit (a
// training) never holds the others up. `stop` is polled before and after each unit: a unit
// during which it became true is dropped (it may have been cut short). Every rank must call
// farm() with the same phase number (other ranks pass an empty list); it returns on every
// rank once all units are done or stopped. Single process: `threads` local threads.
void farm(int phase, const std::vector<int>& units, int threads, const FarmWork& work,
          const FarmDone& done, const std::function<bool()>& stop);

// Rank 0's value on every rank (the identity without MPI).
nlohmann::json broadcast(const nlohmann::json& from_rank0);

}  // namespace tdctm::harness::detail

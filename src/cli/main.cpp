// The tdctm command: one subcommand per job; every error is one line on stderr, exit code 2
// (bad input) or 1 (internal error); 130 after Ctrl-C (143 after SIGTERM) once what was done
// is saved.
#include <Eigen/Core>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include <toml.hpp>

#include "common.hpp"
#include "tdctm/harness/mpi.hpp"
#include "tdctm/version_info.hpp"

namespace {
int run(int argc, char** argv);
}  // namespace

// Under mpirun (harness/mpi.hpp) every rank runs main; only `compare` is shared out, every
// other command runs on rank 0. Messages come from rank 0 (the ranks fail alike on bad input);
// an internal error on any rank ends them all (MPI_Abort), so that none waits for it forever.
int main(int argc, char** argv) {
  tdctm::harness::mpi::init(&argc, &argv);
  int code = 0;
  if (tdctm::harness::mpi::size() > 1 && tdctm::harness::mpi::rank() != 0) {
    std::string sub;
    for (int i = 1; i < argc && sub.empty(); ++i)
      if (argv[i][0] != '-') sub = argv[i];
    if (sub != "compare") {
      tdctm::harness::mpi::finalize();
      return 0;
    }
  }
  code = run(argc, argv);
  if (code == 1) tdctm::harness::mpi::abort(1);
  tdctm::harness::mpi::finalize();
  return code;
}

namespace {
// stderr of rank 0 (the others stay silent: they fail the same way, or rank 0 speaks for them).
std::ostream& err() {
  static std::ostream null(nullptr);
  return tdctm::harness::mpi::rank() == 0 ? std::cerr : null;
}

int run(int argc, char** argv) {
  // One thread per Eigen product unless a solver asks for more (ddpg:threads): the harness
  // already runs realizations in parallel. (With ddpg:threads=2 on a shared machine, set
  // OMP_WAIT_POLICY=passive in the environment: spinning OpenMP threads collapse under load.)
  Eigen::setNbThreads(1);
  CLI::App app{"tdctm: 3D trajectory design for a multi-antenna UAV serving ground terminals.\n"
               "Runs the paper's DRL-TDCTM and classical planners on one simulator."};
  app.set_version_flag("--version", std::string("tdctm ") + TDCTM_VERSION + " (commit " +
                                        TDCTM_COMMIT + ")");
  app.require_subcommand(0, 1);
  tdctm::cli::register_city(app);
  tdctm::cli::register_inspect(app);
  tdctm::cli::register_rollout(app);
  std::string command_line = "tdctm";
  for (int i = 1; i < argc; ++i) command_line += std::string(" ") + argv[i];
  tdctm::cli::register_compare(app, command_line);
  tdctm::cli::register_solvers(app);
  tdctm::cli::register_train(app, command_line);
  tdctm::cli::register_report(app);
  tdctm::cli::register_cetsp(app);
  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty()) {
      std::cout << app.help();
      return 0;
    }
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    err() << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const tdctm::scenario::ScenarioError& e) {
    err() << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const toml::exception& e) {
    err() << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const tdctm::cli::Interrupted& e) {
    err() << "tdctm: interrupted: " << e.what() << '\n';
    return e.code();
  } catch (const tdctm::cli::UsageError& e) {
    err() << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "tdctm: internal error"
              << (tdctm::harness::mpi::size() > 1 ? " (rank " + std::to_string(tdctm::harness::mpi::rank()) + ")" : "")
              << ": " << e.what() << '\n';
    return 1;
  }
  return 0;
}
}  // namespace

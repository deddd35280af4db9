// The tdctm command: one subcommand per job; every error is one line on stderr, exit code 2
// (bad input) or 1 (internal error); 130 after Ctrl-C (143 after SIGTERM) once what was done
// is saved.
#include <Eigen/Core>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include <toml.hpp>

#include "common.hpp"
#include "tdctm/version_info.hpp"

int main(int argc, char** argv) {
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
    std::cerr << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const tdctm::scenario::ScenarioError& e) {
    std::cerr << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const toml::exception& e) {
    std::cerr << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const tdctm::cli::Interrupted& e) {
    std::cerr << "tdctm: interrupted: " << e.what() << '\n';
    return e.code();
  } catch (const tdctm::cli::UsageError& e) {
    std::cerr << "tdctm: error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "tdctm: internal error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}

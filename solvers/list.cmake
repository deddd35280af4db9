# One line per solver folder. A new solver: a folder with a register_solver_NAME function,
# and one line here.
tdctm_solver(scan)
tdctm_solver(aco)
tdctm_solver(ddpg)
tdctm_solver(random)
tdctm_solver(ompl)
tdctm_solver(greedy)
# Libraries used by solvers, without a registration of their own.
tdctm_solver_lib(refine)

// The implicit integrators' linear solver settings and report (core/krylov_solver.hpp,
// docs/implicit.md): IntegratorSettings.solver, State.solve.
#include "bindings.hpp"
#include "sphcut/core/krylov_solver.hpp"

namespace sphcut::python {

void bind_solver(py::module_& m) {
  py::enum_<KrylovMethod>(m, "KrylovMethod",
                          "Krylov method of the implicit solve (scene key time.solver.method).")
      .value("AUTO", KrylovMethod::Automatic,
             "Conjugate gradients if the operator is measured symmetric, else BiCGSTAB.")
      .value("CG", KrylovMethod::ConjugateGradient, "Preconditioned conjugate gradients.")
      .value("BICGSTAB", KrylovMethod::BiCgStab, "Right-preconditioned BiCGSTAB.");
  py::enum_<PreconditionerKind>(
      m, "PreconditionerKind",
      "Preconditioner of the implicit solve (scene key time.solver.preconditioner).")
      .value("BLOCK_JACOBI", PreconditionerKind::BlockJacobi,
             "The inverse of each row's 3x3 diagonal block (the default).")
      .value("INCOMPLETE_CHOLESKY", PreconditionerKind::IncompleteCholesky,
             "Eigen's incomplete Cholesky of I - beta K, kept across cuts until it needs too "
             "many iterations (symmetric operators; else block Jacobi).")
      .value("CHOLESKY", PreconditionerKind::Cholesky,
             "A sparse Cholesky factor of I - beta K (exact until the operator changes), kept "
             "across cuts as a preconditioner until it needs too many iterations.")
      .value("MULTIGRID", PreconditionerKind::Multigrid,
             "Aggregation AMG V-cycle on the lattice, rebuilt at each operator change "
             "(symmetric operators; else block Jacobi).");

  py::class_<SolverSettings>(m, "SolverSettings",
                             "Linear solver of the implicit integrators (scene key time.solver).")
      .def(py::init([](KrylovMethod method, Real tolerance, int max_iterations,
                       PreconditionerKind preconditioner) {
             require(tolerance >= 1e-14 && tolerance < 1, "tolerance", tolerance,
                     "must lie in [1e-14, 1) (relative residual)");
             require(max_iterations >= 1 && max_iterations <= 100000, "max_iterations",
                     max_iterations, "must lie in [1, 100000]");
             SolverSettings s;
             s.method = method;
             s.tolerance = tolerance;
             s.max_iterations = max_iterations;
             s.preconditioner = preconditioner;
             return s;
           }),
           py::arg("method") = KrylovMethod::Automatic, py::arg("tolerance") = 1e-8,
           py::arg("max_iterations") = 500,
           py::arg("preconditioner") = PreconditionerKind::BlockJacobi,
           "Solver settings; the ranges are the scene parser's (ValueError naming the "
           "argument otherwise).")
      .def_readwrite("method", &SolverSettings::method, "KrylovMethod.")
      .def_readwrite("tolerance", &SolverSettings::tolerance,
                     "Stop when |b - A x| <= tolerance |b| (relative residual).")
      .def_readwrite("max_iterations", &SolverSettings::max_iterations,
                     "Iteration limit per step (a solve stopping there is counted, not fatal).")
      .def_readwrite("preconditioner", &SolverSettings::preconditioner, "PreconditionerKind.")
      .def(
          "__repr__",
          [](const SolverSettings& s) {
            return "SolverSettings(method=" + std::to_string(static_cast<int>(s.method)) +
                   ", tolerance=" + std::to_string(s.tolerance) +
                   ", max_iterations=" + std::to_string(s.max_iterations) +
                   ", preconditioner=" + std::to_string(static_cast<int>(s.preconditioner)) + ")";
          },
          "Short description.");

  py::class_<SolveReport>(m, "SolveReport",
                          "What the latest implicit step's solve did (State.solve).")
      .def_readonly("method", &SolveReport::method, "KrylovMethod used (never AUTO after a solve).")
      .def_readonly("preconditioner", &SolveReport::preconditioner, "PreconditionerKind used.")
      .def_readonly("refactored", &SolveReport::refactored,
                    "Whether a factorisation preconditioner was computed for this solve.")
      .def_readonly("iterations", &SolveReport::iterations, "Krylov iterations.")
      .def_readonly("residual", &SolveReport::residual, "Relative residual reached.")
      .def_readonly("tolerance", &SolveReport::tolerance, "The tolerance it was given.")
      .def_readonly("converged", &SolveReport::converged, "Whether it reached the tolerance.");
}

}  // namespace sphcut::python

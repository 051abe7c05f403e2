// Builds a tiny model with the installed library, advances it one step and checks that
// the state is finite. Exit code 0 on success.
#include <cmath>
#include <cstdio>
#include <sphcut/core/integrator.hpp>
#include <sphcut/core/model.hpp>
#include <sphcut/core/state.hpp>

int main() {
  sphcut::ModelSpec spec;
  spec.body.counts = {3, 3, 3};
  spec.gravity = sphcut::Vec3(0.0, 0.0, -0.1);  // something to integrate
  const sphcut::Model model = sphcut::build_model(spec);
  sphcut::State state = sphcut::make_state(model);
  sphcut::step(model, state, 0.01, {});

  bool finite = std::isfinite(state.time) && state.step == 1;
  for (std::size_t i = 0; i < state.displacement.size(); ++i)
    finite = finite && state.displacement[i].allFinite() && state.velocity[i].allFinite();
  std::printf("sphcut consumer: %d particles, one step, state %s\n", model.particle_count(),
              finite ? "finite" : "NOT finite");
  return finite ? 0 : 1;
}

#include "sphcut/core/state.hpp"

#include "sphcut/core/model.hpp"

namespace sphcut {

State make_state(const Model& model) {
  const std::size_t n = static_cast<std::size_t>(model.particle_count());
  State s;
  for (std::vector<Vec3>* field :
       {&s.displacement, &s.velocity, &s.acceleration, &s.previous_acceleration, &s.work,
        &s.scratch_displacement, &s.scratch_velocity})
    field->assign(n, Vec3::Zero());
  s.work_planes.assign(3 * n, 0.0);
  return s;
}

void mark_topology_change(State& state) {
  state.acceleration_valid = false;
  state.history = 0;
  state.solver_work.valid = false;
  state.float_rows_valid = false;
  state.work_planes_valid = false;
}

}  // namespace sphcut

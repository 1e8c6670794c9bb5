// MuJoCo pipeline stages a model has nothing for (mujoco_plant.hpp, docs/sim.md "Step"):
// the plant switches them off, which skips their per-step loops and changes no result.
#include <mujoco/mujoco.h>

#include "coman/sim/mujoco_plant.hpp"

namespace coman::sim {

namespace {

template <typename T>
bool all_zero(const T* a, mjtSize n) {
  for (mjtSize i = 0; i < n; ++i)
    if (a[i] != 0) return false;
  return true;
}

}  // namespace

int mujoco_unused_stages(const mjModel* m) {
  int flags = mjDSBL_SENSOR;   // the plant reads none of MuJoCo's sensors; they do not act on the physics
  if (m->neq == 0) flags |= mjDSBL_EQUALITY;
  if (all_zero(m->jnt_limited, m->njnt) && all_zero(m->tendon_limited, m->ntendon)) flags |= mjDSBL_LIMIT;
  if (all_zero(m->dof_frictionloss, m->nv) && all_zero(m->tendon_frictionloss, m->ntendon))
    flags |= mjDSBL_FRICTIONLOSS;
  // Springs and dampers go off together: with both off MuJoCo skips every passive force
  // (gravity compensation, fluid, flex elasticity, adhesion, passive plugins too), so the
  // model must have none of those either.
  const bool no_passive = all_zero(m->jnt_stiffness, m->njnt) && all_zero(m->jnt_stiffnesspoly, mjNPOLY * m->njnt) &&
                          all_zero(m->dof_damping, m->nv) && all_zero(m->dof_dampingpoly, mjNPOLY * m->nv) &&
                          all_zero(m->tendon_stiffness, m->ntendon) &&
                          all_zero(m->tendon_stiffnesspoly, mjNPOLY * m->ntendon) &&
                          all_zero(m->tendon_damping, m->ntendon) &&
                          all_zero(m->tendon_dampingpoly, mjNPOLY * m->ntendon) &&
                          all_zero(m->body_gravcomp, m->nbody) && m->opt.density == 0 && m->opt.viscosity == 0 &&
                          m->nflex == 0 && m->nu == 0 && m->nplugin == 0;
  if (no_passive) flags |= mjDSBL_SPRING | mjDSBL_DAMPER;
  return flags;
}

}  // namespace coman::sim

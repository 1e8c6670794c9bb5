// The MuJoCo plant (mujoco_plant.hpp, docs/sim.md): MuJoCo's rigid bodies and contacts, the
// contact plant's series-elastic drives.
#include "coman/sim/mujoco_plant.hpp"

#include <mujoco/mujoco.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "coman/sim/ft.hpp"

namespace coman::sim {

std::string mujoco_version() { return mj_versionString(); }

namespace {

[[noreturn]] void bad_model(const std::string& path, const std::string& what) {
  throw OptionsError("PlantOptions.mujoco.model = '" + path + "': " + what);
}

// "drive=joint,drive=joint" -> the joint of each drive (default: the config's drive names).
std::array<std::string, kNumDrives> joint_names(const ComanModels& models, const std::string& map) {
  std::array<std::string, kNumDrives> names = models.config.robot.joints;
  std::stringstream ss(map);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw OptionsError("PlantOptions.mujoco.joint_map: '" + item + "': expected drive=joint");
    const std::string drive = item.substr(0, eq), joint = item.substr(eq + 1);
    bool found = false;
    for (int i = 0; i < kNumDrives; ++i)
      if (models.config.robot.joints[i] == drive) {
        names[i] = joint;
        found = true;
      }
    if (!found) {
      std::string all;
      for (const std::string& j : models.config.robot.joints) all += " " + j;
      throw OptionsError("PlantOptions.mujoco.joint_map: '" + drive + "' is not a drive; expected one of:" + all);
    }
  }
  return names;
}

inline double pitch_of(const mjtNum* xmat) { return std::atan2(xmat[2], xmat[0]); }

}  // namespace

std::string mujoco_model_path(const ComanModels& models, const MujocoOptions& o) {
  if (!o.model.empty()) return o.model;
  std::string u = models.config.robot.urdf_path;
  const std::string ext = ".urdf";
  if (u.size() > ext.size() && u.compare(u.size() - ext.size(), ext.size(), ext) == 0)
    u.resize(u.size() - ext.size());
  return u + "_mujoco.xml";
}

std::unique_ptr<Plant> make_mujoco_plant(std::shared_ptr<const ComanModels> models, const PlantOptions& o) {
  return std::make_unique<MujocoPlant>(std::move(models), o);
}

MujocoPlant::MujocoPlant(std::shared_ptr<const ComanModels> models, const PlantOptions& o)
    : Plant(models, o, "mujoco", 1e-3, Integrator::SemiImplicitEuler),
      path_(mujoco_model_path(*models_, opt_.mujoco)) {
  if (integrator_ != Integrator::SemiImplicitEuler)
    throw OptionsError(std::string("PlantOptions.integrator = ") + integrator_name(integrator_) +
                       ": the MuJoCo plant steps with MuJoCo's integrator (the model's: Euler or implicit), "
                       "use 'default'");
  if (opt_.contact.lock_joints || !opt_.contact.ground)
    throw OptionsError("PlantOptions.contact: lock_joints and ground = false are the contact plant's; the "
                       "MuJoCo plant's ground and joints are its model's");
  if (!std::ifstream(path_).good())
    bad_model(path_, "cannot read the file (the generated model: python -m coman.mujoco_model)");
  char err[1000] = "";
  m_ = mj_loadXML(path_.c_str(), nullptr, err, sizeof err);
  if (!m_) bad_model(path_, std::string("MuJoCo cannot load it: ") + err);
  try {
    const int integ = m_->opt.integrator;
    if (integ != mjINT_EULER && integ != mjINT_IMPLICIT && integ != mjINT_IMPLICITFAST)
      bad_model(path_, "option integrator must be Euler, implicit or implicitfast (the drives are "
                       "integrated beside a single-stage step)");
    if (m_->nu != 0 || m_->na != 0)
      bad_model(path_, "has actuators; the drives are the plant's own (remove the <actuator> section)");
    m_->opt.timestep = h_;   // the plant's internal step (internal_step option)
    // One robot is one constraint island: MuJoCo's island discovery and its per-island
    // dispatch cost 16 % of a step here and change nothing (docs/sim.md, "Step").
    m_->opt.disableflags |= mjDSBL_ISLAND;
    // Stages this model has nothing for (sensors, equality, limits, frictionloss, passive
    // forces): off, 1.8 k of the 55 k instructions of a step, bit for bit the same results.
    m_->opt.disableflags |= mujoco_unused_stages(m_);
    const RobotConfig& rc = models_->config.robot;
    auto body = [&](const std::string& name) {
      const int id = mj_name2id(m_, mjOBJ_BODY, name.c_str());
      if (id < 0) bad_model(path_, "has no body '" + name + "' (the config's robot names)");
      return id;
    };
    auto site = [&](const std::string& name) {
      const int id = mj_name2id(m_, mjOBJ_SITE, name.c_str());
      if (id < 0) bad_model(path_, "has no site '" + name + "' (the config's robot names)");
      return id;
    };
    const auto joints = joint_names(*models_, opt_.mujoco.joint_map);
    for (int i = 0; i < kNumDrives; ++i) {
      const int j = mj_name2id(m_, mjOBJ_JOINT, joints[i].c_str());
      if (j < 0 || m_->jnt_type[j] != mjJNT_HINGE)
        throw OptionsError("PlantOptions.mujoco.joint_map: the model " + path_ + " has no hinge joint '" +
                           joints[i] + "' for drive " + rc.joints[i]);
      qadr_[i] = m_->jnt_qposadr[j];
      vadr_[i] = m_->jnt_dofadr[j];
    }
    ub_body_ = body(rc.upper_body);
    for (int b = 1; b < m_->nbody; ++b) {   // the upper body and the bodies below it
      int a = b;
      while (a != 0 && a != ub_body_) a = m_->body_parentid[a];
      if (a == ub_body_) robot_bodies_.push_back(b);
    }
    const FootNames* feet[2] = {&rc.left, &rc.right};
    for (int f = 0; f < 2; ++f) {
      foot_body_[f] = body(feet[f]->foot);
      sole_site_[f] = site(feet[f]->sole);
      ft_site_[f] = site(feet[f]->ft_sensor);
      if (m_->site_bodyid[sole_site_[f]] != foot_body_[f] || m_->site_bodyid[ft_site_[f]] != foot_body_[f])
        bad_model(path_, "the sole and FT sites must be on the foot body '" + feet[f]->foot + "'");
      sole_x_local_[f] = m_->site_pos[3 * sole_site_[f]];
    }
    // The upper body's root: slide x, slide z, hinge y (the generated model) or a free joint.
    for (int k = 0; k < m_->body_jntnum[ub_body_]; ++k) {
      const int j = m_->body_jntadr[ub_body_] + k;
      const mjtNum* a = m_->jnt_axis + 3 * j;
      const int t = m_->jnt_type[j];
      const bool ax = a[0] == 1 && a[1] == 0 && a[2] == 0, ay = a[0] == 0 && a[1] == 1 && a[2] == 0,
                 az = a[0] == 0 && a[1] == 0 && a[2] == 1;
      int slot = -1;
      if (t == mjJNT_FREE) {
        free_q_ = m_->jnt_qposadr[j];
        free_v_ = m_->jnt_dofadr[j];
        continue;
      }
      if (t == mjJNT_SLIDE && ax) slot = 0;
      else if (t == mjJNT_SLIDE && az) slot = 1;
      else if (t == mjJNT_HINGE && ay) slot = 2;
      if (slot < 0) bad_model(path_, "the upper body's joints must be slide x, slide z, hinge y or one free joint");
      root_q_[slot] = m_->jnt_qposadr[j];
      root_v_[slot] = m_->jnt_dofadr[j];
    }
    const bool planar = root_q_[0] >= 0 && root_q_[1] >= 0 && root_q_[2] >= 0;
    if (planar == (free_q_ >= 0))
      bad_model(path_, "the upper body needs a planar root (slide x, slide z, hinge y) or a free joint");
    state_spec_ = mjSTATE_FULLPHYSICS | mjSTATE_WARMSTART;
    state_size_ = mj_stateSize(m_, state_spec_);
    if (state_size_ > PlantOwnState::kCapacity)
      bad_model(path_, "its state (" + std::to_string(state_size_) + " values) exceeds PlantOwnState::kCapacity = " +
                           std::to_string(PlantOwnState::kCapacity));
    state_buf_.assign(static_cast<std::size_t>(state_size_), 0.0);
    d_ = mj_makeData(m_);
    if (!d_) bad_model(path_, "mj_makeData failed");
    apply_link_model_errors(*models, path_, m_, d_);
  } catch (...) {
    if (d_) mj_deleteData(d_);
    mj_deleteModel(m_);
    throw;
  }
  drive_ = SeaDrive::from(models_->config.sea);
  reset(InitialState{});
}

// The imperfections' link-model errors (mass, CoM, inertia: drawn once, into the plant's own
// models_, by the Plant base) carried onto the MJCF's bodies, link by link, as the change
// from the controller's model `nominal`: mass x (m'/m), the principal inertias x tr(I')/tr(I)
// (the draw scales the whole tensor, and the trace does not depend on MuJoCo's principal
// axes), the CoM moved by c' - c in the body frame, which is the URDF link's frame in the
// generated model (and must be in a user's model with model errors).  mj_setConst then
// recomputes what depends on them (subtree masses, the reference inertia).
void MujocoPlant::apply_link_model_errors(const ComanModels& nominal, const std::string& path, mjModel* m,
                                          mjData* d) const {
  if (models_.get() == &nominal) return;   // no model errors: the same models
  for (const LinkInfo& pert : models_->robot.links) {
    const LinkInfo* nom = nominal.robot.find_link(pert.name);
    if (!nom || !nom->has_inertial || nom->mass <= 0.0) continue;
    const int b = mj_name2id(m, mjOBJ_BODY, pert.name.c_str());
    if (b < 0)
      throw OptionsError("PlantOptions.imperfections: link mass, CoM and inertia errors need a body '" + pert.name +
                         "' (the URDF's link) in the MuJoCo model " + path);
    m->body_mass[b] *= pert.mass / nom->mass;
    const double tr = nom->inertia.trace();
    if (tr > 0.0)
      for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] *= pert.inertia.trace() / tr;
    for (int k = 0; k < 3; ++k) m->body_ipos[3 * b + k] += pert.com[k] - nom->com[k];
  }
  mj_setConst(m, d);
}

MujocoPlant::~MujocoPlant() {
  mj_deleteData(d_);
  mj_deleteModel(m_);
}

double MujocoPlant::body_pitch(int body) const { return pitch_of(d_->xmat + 9 * body); }

// The robot's CoM velocity: sum of m_b v_b over the upper body's subtree over its mass, each
// body's CoM velocity from MuJoCo's cvel of this state (rotation w, translation v about its
// tree's subtree_com c): v + w x (x_ipos - c).  mj_subtreeVel's subtree_linvel to rounding,
// without its per-body angular momenta (2.4 k instructions per tick; docs/sim.md "Step").
Vec2 MujocoPlant::com_velocity() const {
  double mv_x = 0.0, mv_z = 0.0;
  for (const int b : robot_bodies_) {
    const mjtNum* w = d_->cvel + 6 * b;
    const mjtNum* c = d_->subtree_com + 3 * m_->body_rootid[b];
    const mjtNum* x = d_->xipos + 3 * b;
    const double r[3] = {x[0] - c[0], x[1] - c[1], x[2] - c[2]};
    mv_x += m_->body_mass[b] * (w[3] + w[1] * r[2] - w[2] * r[1]);
    mv_z += m_->body_mass[b] * (w[5] + w[0] * r[1] - w[1] * r[0]);
  }
  const double M = m_->body_subtreemass[ub_body_];
  return Vec2(mv_x / M, mv_z / M);
}

void MujocoPlant::set_root(double x, double z, double pitch, double vx, double vz, double wpitch) {
  if (free_q_ >= 0) {
    mjtNum* p = d_->qpos + free_q_;
    p[0] = x, p[1] = 0.0, p[2] = z;
    p[3] = std::cos(0.5 * pitch), p[4] = 0.0, p[5] = std::sin(0.5 * pitch), p[6] = 0.0;
    mjtNum* v = d_->qvel + free_v_;
    v[0] = vx, v[1] = 0.0, v[2] = vz, v[3] = 0.0, v[4] = wpitch, v[5] = 0.0;   // rotation about y: local = world
  } else {
    d_->qpos[root_q_[0]] = x, d_->qpos[root_q_[1]] = z, d_->qpos[root_q_[2]] = pitch;
    d_->qvel[root_v_[0]] = vx, d_->qvel[root_v_[1]] = vz, d_->qvel[root_v_[2]] = wpitch;
  }
}

void MujocoPlant::read_state() {
  if (free_q_ >= 0) {
    const mjtNum* p = d_->qpos + free_q_;
    st_.q[0] = p[0], st_.q[1] = p[2];
    st_.q[2] = 2.0 * std::atan2(p[5], p[3]);   // rotation about y only
    const mjtNum* v = d_->qvel + free_v_;
    st_.v[0] = v[0], st_.v[1] = v[2], st_.v[2] = v[4];
  } else {
    for (int k = 0; k < 3; ++k) {
      st_.q[k] = d_->qpos[root_q_[k]];
      st_.v[k] = d_->qvel[root_v_[k]];
    }
  }
  for (int i = 0; i < kNumDrives; ++i) {
    st_.q[3 + i] = d_->qpos[qadr_[i]];
    st_.v[3 + i] = d_->qvel[vadr_[i]];
  }
}

void MujocoPlant::apply_and_forward(double t) {
  Vec6 link_torque, thdd;
  sea_drive(drive_, drives_, st_.q.segment<6>(3), st_.v.segment<6>(3), st_.theta, st_.theta_dot, Vec6::Zero(),
            h_, link_torque, thdd);
  for (int i = 0; i < kNumDrives; ++i) d_->qfrc_applied[vadr_[i]] = link_torque[i];
  mjtNum* xf = d_->xfrc_applied + 6 * ub_body_;
  for (int k = 0; k < 6; ++k) xf[k] = 0.0;
  // The push point needs the upper body's pose of this state: kinematics first (mj_forward
  // recomputes it; the applied forces do not enter the kinematics).
  if (st_.num_pushes > 0) {
    mj_kinematics(m_, d_);
    const mjtNum* R = d_->xmat + 9 * ub_body_;
    const mjtNum* o = d_->xpos + 3 * ub_body_;
    const mjtNum* c = d_->xipos + 3 * ub_body_;
    for_each_push(t, [&](const Vec2& F, const Vec2& pt) {
      // point (x, 0, z) of the upper-body frame in the world, then (r - com) x F about the CoM.
      const double r[3] = {o[0] + R[0] * pt[0] + R[2] * pt[1], o[1] + R[3] * pt[0] + R[5] * pt[1],
                           o[2] + R[6] * pt[0] + R[8] * pt[1]};
      const double a[3] = {r[0] - c[0], r[1] - c[1], r[2] - c[2]};
      const double f[3] = {F[0], 0.0, F[1]};
      xf[0] += f[0], xf[1] += f[1], xf[2] += f[2];
      xf[3] += a[1] * f[2] - a[2] * f[1];
      xf[4] += a[2] * f[0] - a[0] * f[2];
      xf[5] += a[0] * f[1] - a[1] * f[0];
    });
  }
  mj_forward(m_, d_);
}

void MujocoPlant::advance(const Vec6& V) {
  const double t_begin = time();
  const double h = h_;
  const bool implicit = m_->opt.integrator != mjINT_EULER;
  for (int s = 0; s < substeps_; ++s) {
    // The drive's motor acceleration at the state the forward dynamics in d_ belongs to.
    Vec6 link_torque, thdd;
    sea_drive(drive_, drives_, st_.q.segment<6>(3), st_.v.segment<6>(3), st_.theta, st_.theta_dot, V, h, link_torque,
              thdd);
    if (implicit) mj_implicit(m_, d_);
    else mj_Euler(m_, d_);
    st_.theta_dot += h * thdd;
    st_.theta += h * st_.theta_dot;
    read_state();
    apply_and_forward(t_begin + (s + 1) * h);
  }
}

void MujocoPlant::reset(const InitialState& s) {
  begin_reset(s);
  mj_resetData(m_, d_);
  const int foot = s.phase == Phase::RSS ? 1 : 0;
  set_drive_order_motors(s);
  for (int i = 0; i < kNumDrives; ++i) {
    d_->qpos[qadr_[i]] = s.q[i];
    d_->qvel[vadr_[i]] = s.qdot[i];
  }
  // The placed foot flat (pitch 0), then its sole site at the origin; then the root rates
  // that keep that foot at rest, plus the requested base velocity.
  set_root(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
  mj_kinematics(m_, d_);
  const double pitch = -body_pitch(foot_body_[foot]);
  set_root(0.0, 0.0, pitch, 0.0, 0.0, 0.0);
  mj_kinematics(m_, d_);
  const mjtNum* sole = d_->site_xpos + 3 * sole_site_[foot];
  const double x = -sole[0], z = -sole[2];
  set_root(x, z, pitch, 0.0, 0.0, 0.0);
  mj_forward(m_, d_);
  mjtNum vel[6];   // [angular; linear], world frame
  mj_objectVelocity(m_, d_, mjOBJ_BODY, foot_body_[foot], vel, 0);
  const double wp = -vel[1];
  set_root(x, z, pitch, 0.0, 0.0, wp);
  mj_forward(m_, d_);
  mj_objectVelocity(m_, d_, mjOBJ_SITE, sole_site_[foot], vel, 0);
  set_root(x, z, pitch, -vel[3] + s.base_velocity[0], -vel[5] + s.base_velocity[1], wp + s.base_velocity[2]);
  d_->time = s.time;
  read_state();
  apply_and_forward(time());
  finish_tick(true);
}

void MujocoPlant::perturb_velocity(const Vec6& dqdot, const Vec3& dbase) {
  if (!dqdot.allFinite() || !dbase.allFinite())
    throw OptionsError("perturb_velocity: values must be finite");
  for (int i = 0; i < kNumDrives; ++i) d_->qvel[vadr_[i]] += dqdot[i];
  read_state();
  set_root(st_.q[0], st_.q[1], st_.q[2], st_.v[0] + dbase[0], st_.v[1] + dbase[1], st_.v[2] + dbase[2]);
  read_state();
  apply_and_forward(time());
  finish_tick(false);
}

double MujocoPlant::energy() {
  mj_energyPos(m_, d_);
  mj_energyVel(m_, d_);
  const Vec6 defl = backlash_theta(drives_, st_.theta, st_.q.segment<6>(3)) - st_.q.segment<6>(3);
  return d_->energy[0] + d_->energy[1] + 0.5 * st_.theta_dot.dot(drive_.J.cwiseProduct(st_.theta_dot)) +
         0.5 * defl.dot(drive_.P.cwiseProduct(defl));
}

void MujocoPlant::save_own(OwnStateWriter& w) const {
  mj_getState(m_, d_, state_buf_.data(), state_spec_);
  w.put(state_buf_.data(), state_size_);
}

void MujocoPlant::restore_own(OwnStateReader& r) {
  r.get(state_buf_.data(), state_size_);
  mj_setState(m_, d_, state_buf_.data(), state_spec_);
}

void MujocoPlant::on_restore() {
  // st_ (motors, pushes) and MuJoCo's state are back: the applied forces and the forward
  // dynamics of this state are what the uninterrupted run had in its data.
  apply_and_forward(time());
}

int MujocoPlant::active_contacts() const {
  int n = 0;
  for (int i = 0; i < d_->ncon; ++i) n += d_->contact[i].efc_address >= 0;
  return n;
}

void MujocoPlant::synthesise(SensorFrame& f, PlantTruth& tr) {
  tr = PlantTruth{};
  tr.time = time();
  tr.tick = st_.tick;
  tr.com = Vec2(d_->subtree_com[3 * ub_body_], d_->subtree_com[3 * ub_body_ + 2]);
  tr.com_vel = com_velocity();
  tr.upper_body_pos = Vec2(d_->xpos[3 * ub_body_], d_->xpos[3 * ub_body_ + 2]);
  tr.upper_body_pitch = body_pitch(ub_body_);

  f.q = st_.q.segment<6>(3);
  f.qdot = st_.v.segment<6>(3);
  f.theta = st_.theta;
  f.theta_dot = st_.theta_dot;
  f.tau = sea_joint_torque_sensor(drive_, drives_, f.q, st_.theta);

  std::array<Vec2, 2> F{{Vec2::Zero(), Vec2::Zero()}};
  std::array<double, 2> tau_S{{0.0, 0.0}}, fnum{{0.0, 0.0}};
  std::array<Vec2, 2> S;
  for (int side = 0; side < 2; ++side)
    S[side] = Vec2(d_->site_xpos[3 * ft_site_[side]], d_->site_xpos[3 * ft_site_[side] + 2]);
  double num = 0.0, den = 0.0, lo = 1e300, hi = -1e300;
  for (int i = 0; i < d_->ncon; ++i) {
    const mjContact& c = d_->contact[i];
    if (c.efc_address < 0 || c.geom[0] < 0 || c.geom[1] < 0) continue;
    int side = -1, which = 0;
    for (int g = 0; g < 2 && side < 0; ++g)
      for (int k = 0; k < 2; ++k)
        if (m_->geom_bodyid[c.geom[g]] == foot_body_[k]) side = k, which = g;
    if (side < 0) continue;
    mjtNum cf[6];
    mj_contactForce(m_, d_, i, cf);
    // Contact frame rows: normal (geom[0] -> geom[1]), tangents; the force acts on geom[1].
    const double sgn = which == 1 ? 1.0 : -1.0;
    const Vec2 Fw(sgn * (cf[0] * c.frame[0] + cf[1] * c.frame[3] + cf[2] * c.frame[6]),
                  sgn * (cf[0] * c.frame[2] + cf[1] * c.frame[5] + cf[2] * c.frame[8]));
    if (!(Fw[1] > 0.0)) continue;
    const Vec2 p(c.pos[0], c.pos[2]);
    F[side] += Fw;
    tau_S[side] += moment_at(Fw, 0.0, p, S[side]);
    const double fm = p[0] * Fw[1] - p[1] * Fw[0];   // moment-free point on z = 0
    fnum[side] += fm;
    num += fm;
    den += Fw[1];
    lo = std::min(lo, p[0]);
    hi = std::max(hi, p[0]);
    FootTruth& ft = side == 0 ? tr.left : tr.right;
    ++ft.points;
    const bool heel = m_->geom_pos[3 * c.geom[which]] < sole_x_local_[side];
    (heel ? ft.heel : ft.toe) = true;
  }
  for (int side = 0; side < 2; ++side) {
    FootTruth& ft = side == 0 ? tr.left : tr.right;
    const int body = foot_body_[side];
    ft.contact = ft.points > 0;
    ft.force = F[side];
    ft.sole = Vec2(d_->site_xpos[3 * sole_site_[side]], d_->site_xpos[3 * sole_site_[side] + 2]);
    ft.pitch = body_pitch(body);
    if (F[side][1] > 0.0) ft.cop_x = fnum[side] / F[side][1];
    (side == 0 ? f.ft_left : f.ft_right) = wrench_at(F[side], tau_S[side], S[side], S[side], ft.pitch);
  }
  contact_phase_and_cop(tr, num, den, lo, hi, st_.phase);
}

}  // namespace coman::sim

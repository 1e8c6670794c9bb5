#include "coman/core/coman_models.hpp"

#include <cmath>

#include "coman/core/errors.hpp"

namespace coman {

namespace {

const JointInfo& need_joint(const RobotDescription& r, const std::string& cfg,
                            const std::string& key, const std::string& name) {
  const JointInfo* j = r.find_joint(name);
  if (!j)
    throw ModelError(r.source + ": joint '" + name + "' (named by " + cfg + " " + key +
                     ") is not in the URDF");
  if (j->type != JointInfo::Type::Revolute)
    throw ModelError(r.source + ": joint '" + name + "' must be revolute");
  return *j;
}

void need_link(const RobotDescription& r, const std::string& cfg, const std::string& key,
               const std::string& name) {
  if (!r.find_link(name))
    throw ModelError(r.source + ": link '" + name + "' (named by " + cfg + " " + key +
                     ") is not in the URDF");
}

bool close(double a, double b) { return std::abs(a - b) <= 1e-12 * (1.0 + std::abs(a)); }

// Left and right legs must agree in everything the sagittal models use.
void check_mirror(const RobotDescription& r, const std::string& left, const std::string& right) {
  const JointInfo* jl = r.find_joint(left);
  const JointInfo* jr = r.find_joint(right);
  auto bad = [&](const std::string& what) {
    throw ModelError(r.source + ": joints '" + left + "' and '" + right +
                     "' differ in " + what +
                     "; the DS model lumps both legs and LSS mirrors RSS, so the legs must be "
                     "sagittal mirror images");
  };
  if (!close(jl->origin.x(), jr->origin.x()) || !close(jl->origin.z(), jr->origin.z()))
    bad("origin x/z");
  if (!close(jl->lower, jr->lower) || !close(jl->upper, jr->upper)) bad("limits");
  const LinkInfo* ll = r.find_link(jl->child);
  const LinkInfo* lr = r.find_link(jr->child);
  if (!close(ll->mass, lr->mass)) bad("child link mass");
  if (!close(ll->com.x(), lr->com.x()) || !close(ll->com.z(), lr->com.z())) bad("child CoM x/z");
  if (!close(ll->inertia(1, 1), lr->inertia(1, 1))) bad("child pitch inertia");
}

}  // namespace

std::shared_ptr<const ComanModels> build_coman_models(const ComanConfig& cfg,
                                                      const RobotDescription& robot) {
  const auto& j = cfg.robot.joints;
  const std::string& src = cfg.source;
  for (int i = 0; i < kNumDrives; ++i)
    need_joint(robot, src, "robot.joints[" + std::to_string(i) + "]", j[i]);
  need_link(robot, src, "robot.upper_body", cfg.robot.upper_body);
  for (const auto* f : {&cfg.robot.left, &cfg.robot.right}) {
    const std::string side = f == &cfg.robot.left ? "robot.left" : "robot.right";
    need_link(robot, src, side + ".foot", f->foot);
    need_link(robot, src, side + ".sole", f->sole);
    need_link(robot, src, side + ".ft_sensor", f->ft_sensor);
  }
  // Drive order LA LK LH RH RK RA: drive i (left) and 5 - i (right) are the same joint.
  for (int i = 0; i < 3; ++i) check_mirror(robot, j[i], j[5 - i]);

  auto out = std::make_shared<ComanModels>();
  out->config = cfg;
  out->robot = robot;

  // Single support: support ankle, knee, hip, swing hip, knee, ankle.
  auto single = [&](Phase ph, const FootNames& support, const FootNames& swing, bool left) {
    PlanarModelSpec s;
    s.name = phase_name(ph);
    s.root_link = support.foot;
    s.anchor_frame = support.sole;
    s.gravity = cfg.robot.gravity;
    s.joints = left ? std::vector<std::string>{j[0], j[1], j[2], j[3], j[4], j[5]}
                    : std::vector<std::string>{j[5], j[4], j[3], j[2], j[1], j[0]};
    PlanarModel m = build_planar_model(robot, s);
    MatS S = MatS::Zero(kNumDrives, 6);
    for (int i = 0; i < 6; ++i) S(left ? i : 5 - i, i) = 1.0;
    FlexibleJointModel fm = make_flexible_joint_model(ph, std::move(m), S, cfg.sea);
    fm.swing_ankle_frame = fm.rigid.frame_index(swing.foot);
    fm.swing_sole_frame = fm.rigid.frame_index(swing.sole);
    fm.support_sole_frame = fm.rigid.frame_index(support.sole);
    fm.left_ft_frame = fm.rigid.frame_index(cfg.robot.left.ft_sensor);
    fm.right_ft_frame = fm.rigid.frame_index(cfg.robot.right.ft_sensor);
    return fm;
  };
  out->lss = single(Phase::LSS, cfg.robot.left, cfg.robot.right, true);
  out->rss = single(Phase::RSS, cfg.robot.right, cfg.robot.left, false);

  // Double support: the left chain with both legs' masses (x2), feet together and flat.
  PlanarModelSpec ds;
  ds.name = "DS";
  ds.root_link = cfg.robot.left.foot;
  ds.anchor_frame = cfg.robot.left.sole;
  ds.gravity = cfg.robot.gravity;
  ds.joints = {j[0], j[1], j[2]};
  ds.joint_labels = {"ankle", "knee", "hip"};
  for (const auto& jn : {j[0], j[1], j[2]}) {
    ds.mass_multiplier[robot.find_joint(jn)->child] = 2.0;
  }
  PlanarModel dsm = build_planar_model(robot, ds);
  MatS Sm = MatS::Zero(kNumDrives, 3);
  for (int i = 0; i < 3; ++i) {
    Sm(i, i) = 1.0;
    Sm(5 - i, i) = 1.0;
  }
  out->ds = make_flexible_joint_model(Phase::DS, std::move(dsm), Sm, cfg.sea);
  out->ds.support_sole_frame = out->ds.rigid.frame_index(cfg.robot.left.sole);
  out->ds.left_ft_frame = out->ds.rigid.frame_index(cfg.robot.left.ft_sensor);
  out->ds.right_ft_frame = out->ds.rigid.frame_index(cfg.robot.right.ft_sensor);   // -1: one lumped foot
  return out;
}

std::shared_ptr<const ComanModels> load_coman_models(const std::string& config_path,
                                                     const std::string& variant) {
  const ComanConfig cfg = load_coman_config(config_path, variant);
  const RobotDescription robot = load_urdf(cfg.robot.urdf_path);
  return build_coman_models(cfg, robot);
}

}  // namespace coman

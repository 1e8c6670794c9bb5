// The MuJoCo pipeline stages the plant switches off (mujoco_unused_stages, mujoco_stages.cpp):
// only what a model has nothing for, and switching them off changes no bit of MuJoCo's
// forward dynamics or of a run of steps on the generated model.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "coman/sim/mujoco_plant.hpp"
#include "sim_test_support.hpp"

using namespace coman::sim;

namespace {

constexpr int kAll = mjDSBL_SENSOR | mjDSBL_EQUALITY | mjDSBL_LIMIT | mjDSBL_FRICTIONLOSS | mjDSBL_SPRING | mjDSBL_DAMPER;

std::string generated_xml() {
  std::ifstream f(mujoco_model_path(*coman::test::stock_models(), MujocoOptions{}));
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

mjModel* load(const std::string& xml) {
  // One file per process: ctest -j runs this file's tests as parallel processes, and a shared
  // name let one overwrite the model while the other loaded it (a failure seen once at -j2).
  const std::string path = ::testing::TempDir() + "/stages_model_" + std::to_string(::getpid()) + ".xml";
  std::ofstream(path) << xml;
  char err[1000] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
  std::remove(path.c_str());
  EXPECT_NE(m, nullptr) << err;
  return m;
}

int stages_of(const std::string& xml) {
  mjModel* m = load(xml);
  if (!m) return -1;
  const int f = mujoco_unused_stages(m);
  mj_deleteModel(m);
  return f;
}

TEST(MujocoStages, OffOnlyWhatTheModelHasNothingFor) {
  const std::string xml = generated_xml();
  EXPECT_EQ(stages_of(xml), kAll);
  const std::string joint = R"(<joint damping="0" armature="0"/>)";
  // Each feature keeps its stage (and only passive features keep both springs and dampers).
  EXPECT_EQ(stages_of(replaced(xml, joint, R"(<joint damping="0.1" armature="0"/>)")),
            kAll & ~(mjDSBL_SPRING | mjDSBL_DAMPER));
  EXPECT_EQ(stages_of(replaced(xml, joint, R"(<joint damping="0" armature="0" stiffness="2"/>)")),
            kAll & ~(mjDSBL_SPRING | mjDSBL_DAMPER));
  EXPECT_EQ(stages_of(replaced(xml, joint, R"(<joint damping="0" armature="0" frictionloss="0.1"/>)")),
            kAll & ~mjDSBL_FRICTIONLOSS);
  EXPECT_EQ(stages_of(replaced(xml, R"(<joint name="l_knee_pitch" type="hinge" axis="0 1 0"/>)",
                               R"(<joint name="l_knee_pitch" type="hinge" axis="0 1 0" limited="true" range="0 2"/>)")),
            kAll & ~mjDSBL_LIMIT);
  EXPECT_EQ(stages_of(replaced(xml, "</worldbody>",
                               R"(</worldbody><equality><joint joint1="l_knee_pitch" joint2="r_knee_pitch"/></equality>)")),
            kAll & ~mjDSBL_EQUALITY);
  EXPECT_EQ(stages_of(replaced(xml, R"(<body name="l_foot" pos)", R"(<body name="l_foot" gravcomp="0.5" pos)")),
            kAll & ~(mjDSBL_SPRING | mjDSBL_DAMPER));
  EXPECT_EQ(stages_of(replaced(xml, R"(gravity="0 0 -9.81")", R"(gravity="0 0 -9.81" density="1.2")")),
            kAll & ~(mjDSBL_SPRING | mjDSBL_DAMPER));
}

// The generated model standing on its four contacts, driven by joint torques for 300 steps of
// 1 ms (all four contacts to the end): with and without the stages off, every qpos, qvel, qacc and contact force the same.
TEST(MujocoStages, SwitchingThemOffChangesNoBit) {
  mjModel* m = load(generated_xml());
  ASSERT_NE(m, nullptr);
  m->opt.timestep = 1e-3;
  m->opt.disableflags |= mjDSBL_ISLAND;
  const int flags[2] = {m->opt.disableflags, m->opt.disableflags | mujoco_unused_stages(m)};
  ASSERT_NE(flags[0], flags[1]);
  mjData* d[2];
  for (int r = 0; r < 2; ++r) {
    m->opt.disableflags = flags[r];
    d[r] = mj_makeData(m);
    d[r]->qpos[1] = 0.489 - 2e-4;   // straight legs, soles 0.2 mm into the floor
    for (int k = 0; k < 300; ++k) {
      for (int j = 3; j < m->nv; ++j) d[r]->qfrc_applied[j] = 0.3 * std::sin(0.02 * k + j);
      mj_step(m, d[r]);
    }
    mj_forward(m, d[r]);
  }
  EXPECT_EQ(d[0]->ncon, 4);
  ASSERT_EQ(d[0]->ncon, d[1]->ncon);
  ASSERT_EQ(d[0]->nefc, d[1]->nefc);
  auto same = [&](const mjtNum* a, const mjtNum* b, long n) { return std::memcmp(a, b, n * sizeof(mjtNum)) == 0; };
  EXPECT_TRUE(same(d[0]->qpos, d[1]->qpos, m->nq));
  EXPECT_TRUE(same(d[0]->qvel, d[1]->qvel, m->nv));
  EXPECT_TRUE(same(d[0]->qacc, d[1]->qacc, m->nv));
  EXPECT_TRUE(same(d[0]->efc_force, d[1]->efc_force, d[0]->nefc));
  for (mjData* x : d) mj_deleteData(x);
  mj_deleteModel(m);
}

}  // namespace

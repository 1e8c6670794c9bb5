// Bad input gives a clear error naming the file and the field.  Each case edits a copy of
// the stock URDF or config in a temporary folder and checks the message.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "coman/core/coman_models.hpp"
#include "coman/core/errors.hpp"
#include "coman/core/gains.hpp"
#include "test_support.hpp"

using namespace coman;
namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void replace_once(std::string& s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  ASSERT_NE(pos, std::string::npos) << "test setup: '" << from << "' not found";
  s.replace(pos, from.size(), to);
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("coman-bad-input-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    urdf_ = slurp(coman::test::source_path("models/coman_sagittal.urdf"));
    config_ = slurp(coman::test::source_path("config/coman.yaml"));
    replace_once(config_, "urdf: ../models/coman_sagittal.urdf", "urdf: robot.urdf");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes both files and returns the message of the exception load_coman_models throws.
  template <class E>
  std::string load_error() {
    std::ofstream(dir_ / "robot.urdf") << urdf_;
    std::ofstream(dir_ / "coman.yaml") << config_;
    try {
      load_coman_models((dir_ / "coman.yaml").string());
    } catch (const E& e) {
      return e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "wrong exception type: " << e.what();
      return "";
    }
    ADD_FAILURE() << "no exception";
    return "";
  }

  fs::path dir_;
  std::string urdf_, config_;
};

#define EXPECT_HAS(msg, part) EXPECT_NE((msg).find(part), std::string::npos) << (msg)

TEST_F(BadInput, StockFilesLoad) {
  std::ofstream(dir_ / "robot.urdf") << urdf_;
  std::ofstream(dir_ / "coman.yaml") << config_;
  EXPECT_NO_THROW(load_coman_models((dir_ / "coman.yaml").string()));
}

TEST_F(BadInput, MissingLink) {
  replace_once(config_, "upper_body: upper_body", "upper_body: torso");
  const std::string m = load_error<ModelError>();
  EXPECT_HAS(m, "robot.urdf");
  EXPECT_HAS(m, "link 'torso'");
  EXPECT_HAS(m, "robot.upper_body");
}

TEST_F(BadInput, MissingJoint) {
  replace_once(urdf_, "name=\"l_knee_pitch\"", "name=\"l_knee\"");
  const std::string m = load_error<ModelError>();
  EXPECT_HAS(m, "robot.urdf");
  EXPECT_HAS(m, "joint 'l_knee_pitch'");
  EXPECT_HAS(m, "robot.joints[1]");
}

TEST_F(BadInput, NegativeMass) {
  replace_once(urdf_, "<mass value=\"2.47\"/>", "<mass value=\"-2.47\"/>");
  const std::string m = load_error<ModelError>();
  EXPECT_HAS(m, "robot.urdf");
  EXPECT_HAS(m, "link 'l_shank'");
  EXPECT_HAS(m, "mass");
}

TEST_F(BadInput, MalformedUrdf) {
  replace_once(urdf_, "</robot>", "");
  const std::string m = load_error<ModelError>();
  EXPECT_HAS(m, "robot.urdf");
  EXPECT_HAS(m, "not a valid URDF");
}

TEST_F(BadInput, AsymmetricLegs) {
  replace_once(urdf_, "<origin xyz=\"0 0 -0.133\" rpy=\"0 0 0\"/>", "<origin xyz=\"0 0 -0.140\" rpy=\"0 0 0\"/>");
  const std::string m = load_error<ModelError>();
  EXPECT_HAS(m, "l_hip_pitch");
  EXPECT_HAS(m, "mirror");
}

TEST_F(BadInput, MissingSeaKey) {
  replace_once(config_, "  motor_damping_D: [25.52", "  # removed: [25.52");
  const std::string m = load_error<ConfigError>();
  EXPECT_HAS(m, "coman.yaml");
  EXPECT_HAS(m, "sea.motor_damping_D");
  EXPECT_HAS(m, "missing");
}

TEST_F(BadInput, MalformedYaml) {
  config_ += "\nsea: [1, 2\n";
  const std::string m = load_error<ConfigError>();
  EXPECT_HAS(m, "coman.yaml");
  EXPECT_HAS(m, "malformed YAML");
}

TEST_F(BadInput, WrongLengthVector) {
  replace_once(config_, "stiffness_P: [395.46, 395.46, 395.46, 395.46, 395.46, 395.46]",
               "stiffness_P: [395.46, 395.46, 395.46, 395.46, 395.46]");
  const std::string m = load_error<ConfigError>();
  EXPECT_HAS(m, "sea.stiffness_P");
  EXPECT_HAS(m, "expected 6 entries");
  EXPECT_HAS(m, "got 5");
}

TEST_F(BadInput, NonFiniteAndNonPositiveValues) {
  replace_once(config_, "motor_inertia_J: [0.1387,", "motor_inertia_J: [.nan,");
  std::string m = load_error<ConfigError>();
  EXPECT_HAS(m, "sea.motor_inertia_J[0]");
  EXPECT_HAS(m, "finite");
  SetUp();
  replace_once(config_, "voltage_limit: 24.0", "voltage_limit: -24.0");
  m = load_error<ConfigError>();
  EXPECT_HAS(m, "sea.voltage_limit");
  EXPECT_HAS(m, "> 0");
}

TEST_F(BadInput, UnknownDampingVariant) {
  replace_once(config_, "damping_variant: default", "damping_variant: soft");
  const std::string m = load_error<ConfigError>();
  EXPECT_HAS(m, "variants.soft");
  EXPECT_HAS(m, "paper-table-3");
}

TEST_F(BadInput, MissingFiles) {
  EXPECT_THROW(load_coman_models((dir_ / "nope.yaml").string()), ConfigError);
  replace_once(config_, "urdf: robot.urdf", "urdf: missing.urdf");
  std::ofstream(dir_ / "coman.yaml") << config_;
  try {
    load_coman_models((dir_ / "coman.yaml").string());
    ADD_FAILURE() << "no exception";
  } catch (const ModelError& e) {
    EXPECT_HAS(std::string(e.what()), "missing.urdf");
    EXPECT_HAS(std::string(e.what()), "cannot open");
  }
}

// A folder where a file belongs: the error names the path and the mistake (std::ifstream
// opens a folder and only fails on the first read, "basic_filebuf::underflow ...").
TEST_F(BadInput, FolderForAFile) {
  const fs::path folder = dir_ / "a_folder";
  fs::create_directories(folder);
  auto config_error = [](auto&& load) -> std::string {
    try {
      load();
    } catch (const ConfigError& e) {
      return e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "wrong exception type: " << e.what();
      return "";
    }
    ADD_FAILURE() << "no exception";
    return "";
  };
  for (const std::string& m : {config_error([&] { load_coman_models(folder.string()); }),
                               config_error([&] { load_gains(folder.string()); })}) {
    EXPECT_HAS(m, folder.string());
    EXPECT_HAS(m, "is a folder, expected a file");
  }
  replace_once(config_, "urdf: robot.urdf", "urdf: a_folder");
  const std::string m = load_error<ModelError>();
  EXPECT_HAS(m, "a_folder: cannot open URDF file (is a folder, expected a file)");
}

TEST(DampingVariant, PaperTable3SelectsPrintedMotorDamping) {
  auto m = load_coman_models(coman::test::source_path("config/coman.yaml"), "paper-table-3");
  EXPECT_EQ(m->config.sea.variant, "paper-table-3");
  EXPECT_DOUBLE_EQ(m->lss.D[0], 0.1387);
  auto d = coman::test::stock_models();
  EXPECT_DOUBLE_EQ(d->lss.D[0], 25.52);
}

}  // namespace

#include "octsuture/scenario.h"

#include <filesystem>
#include <fstream>

#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "octsuture/kinematics/workcell.h"

namespace octsuture {
namespace {

class ScenarioFiles : public ::testing::Test {
 protected:
  std::filesystem::path dir = std::filesystem::temp_directory_path() /
                              ("octsuture_scenario_test_" + std::to_string(::getpid()));
  void SetUp() override { std::filesystem::create_directories(dir); }
  void TearDown() override { std::filesystem::remove_all(dir); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << text;
    return p;
  }
  // the load fails and the message names the file (or --set) and the key
  void ExpectError(const std::string& path, const std::vector<Override>& ov, const std::vector<std::string>& parts) {
    try {
      LoadScenario(path, ov);
      ADD_FAILURE() << "no error";
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
    }
  }
};

TEST_F(ScenarioFiles, ShippedDefaultLoadsAndBuildsAWorkcell) {
  const std::string path = ProjectPath("scenarios/default.yaml");
  const Scenario s = LoadScenario(path);
  EXPECT_EQ(s.name, "default");
  EXPECT_NO_THROW(Workcell::FromScenario(s, path));
}

// The shipped scenario is the imperfect bench: every error source on, and the
// planner's margin for the arm's accuracy; what it writes out is what the
// code defaults to (a file without them is the same bench)
TEST_F(ScenarioFiles, TheShippedDefaultSwitchesEveryErrorSourceOn) {
  const Scenario s = LoadScenario(ProjectPath("scenarios/default.yaml")), d;
  for (const Scenario* x : {&s, &d}) {
    const Scenario::Errors& e = x->errors;
    for (const bool on : {e.grasp, e.repeatability, e.tissue_deformation, e.robot_accuracy, e.servo_tracking,
                          e.scanner_geometry, e.group_index, e.needle_manufacture, e.needle_load, e.tissue_settling,
                          e.wound_variation})
      EXPECT_TRUE(on);
    EXPECT_EQ(x->collision.arm_padding_m, 0.5e-3);
  }
  EXPECT_EQ(s.robot.accuracy.zero_offset_rad, d.robot.accuracy.zero_offset_rad);
  EXPECT_EQ(s.oct.optics.fan_pivot_m, d.oct.optics.fan_pivot_m);
  EXPECT_EQ(s.needle_load.grip_torque_n_m, d.needle_load.grip_torque_n_m);
  EXPECT_EQ(s.wound.variation.centre_m, d.wound.variation.centre_m);
}

// The exact bench's sources are scenario switches by those names, and it
// keeps the paper's three (the grasp, the repeatability, the deformation).
TEST_F(ScenarioFiles, TheExactBenchIsTheNamedSwitchesOff) {
  const std::string path = ProjectPath("scenarios/default.yaml");
  std::vector<Override> off;
  for (const std::string& name : AddedErrorSources()) off.push_back({"errors." + name, "false"});
  EXPECT_EQ(off.size(), 8u);
  const Scenario by_keys = LoadScenario(path, off), exact = ExactBench(LoadScenario(path));
  EXPECT_EQ(ScenarioToYaml(by_keys), ScenarioToYaml(exact));
  const Scenario::Errors& e = exact.errors;
  EXPECT_TRUE(e.grasp && e.repeatability && e.tissue_deformation);
  for (const bool on : {e.robot_accuracy, e.servo_tracking, e.scanner_geometry, e.group_index, e.needle_manufacture,
                        e.needle_load, e.tissue_settling, e.wound_variation})
    EXPECT_FALSE(on);
}

TEST_F(ScenarioFiles, TheShippedBenchScenarioSelectsTheBench) {
  const Scenario s = LoadScenario(ProjectPath("scenarios/bench.yaml"));
  EXPECT_EQ(s.backend, "hil");
  EXPECT_EQ(s.hil.world, "none");
  EXPECT_FALSE(s.hil.yes);
  EXPECT_EQ(s.hil.egm.port, 6510);
  EXPECT_EQ(s.hil.safety.speed_fraction, 0.5);
  EXPECT_EQ(s.hil.digitizer.board, "alazar");
  // a replay board needs its recording; a simulated one, the simulated world
  ExpectError(ProjectPath("scenarios/bench.yaml"), {{"hil.digitizer.board", "replay"}}, {"hil.digitizer.replay"});
  ExpectError(ProjectPath("scenarios/bench.yaml"), {{"hil.digitizer.board", "simulated"}}, {"hil.world: simulated"});
}

TEST_F(ScenarioFiles, EmptyFileGivesTheDefaults) {
  const Scenario s = LoadScenario(Write("empty.yaml", ""));
  const Scenario d;
  EXPECT_EQ(s.seed, d.seed);
  EXPECT_EQ(s.robot.q_home_rad, d.robot.q_home_rad);
}

TEST_F(ScenarioFiles, MissingFile) {
  ExpectError((dir / "nope.yaml").string(), {}, {"nope.yaml", "not found"});
}

TEST_F(ScenarioFiles, MalformedYaml) {
  const std::string p = Write("bad.yaml", "seed: 1\nrobot:\n  urdf: [unclosed\n");
  ExpectError(p, {}, {"bad.yaml:", "malformed YAML"});
}

TEST_F(ScenarioFiles, WrongType) {
  const std::string p = Write("type.yaml", "seed: 1\nrobot:\n  repeatability_m: ten microns\n");
  ExpectError(p, {}, {"type.yaml:3", "robot.repeatability_m", "expected a number"});
  const std::string v = Write("vec.yaml", "oct:\n  field_of_view_m: [0.01, 0.01]\n");
  ExpectError(v, {}, {"vec.yaml:2", "oct.field_of_view_m", "list of 3 numbers"});
  const std::string m = Write("map.yaml", "robot: 3\n");
  ExpectError(m, {}, {"map.yaml:1", "robot", "expected a map"});
  const std::string b = Write("bool.yaml", "collision:\n  allow_needle_in_tissue: maybe\n");
  ExpectError(b, {}, {"bool.yaml:2", "collision.allow_needle_in_tissue", "true or false"});
}

TEST_F(ScenarioFiles, OutOfRange) {
  const std::string p = Write("range.yaml", "needle:\n  width_m: -0.4\n");
  ExpectError(p, {}, {"range.yaml:2", "needle.width_m", "out of range"});
  const std::string i = Write("int.yaml", "ik:\n  max_iterations: 0\n");
  ExpectError(i, {}, {"int.yaml:2", "ik.max_iterations", "out of range"});
  // the name names a folder under results/: it wrote outside it
  for (const char* name : {"../../../../x", "a/b", ".hidden", "x\\\\y"}) {
    const std::string n = Write("name.yaml", std::string("name: ") + name + "\n");
    ExpectError(n, {}, {"name.yaml", "key 'name'", "results/"});
  }
  // a field of view of 5e-324 m gave a depth pixel of 0
  const std::string fov = Write("fov.yaml", "oct:\n  field_of_view_m: [0.01, 5e-324, 0.01]\n");
  ExpectError(fov, {}, {"fov.yaml:2", "oct.field_of_view_m", "out of range"});
  // a prime sweep length is planned for minutes
  const std::string k = Write("k.yaml", "oct:\n  sweep:\n    k_samples: 2689\n");
  ExpectError(k, {}, {"oct.sweep.k_samples", "prime factor"});
  const std::string c = Write("choice.yaml", "backend: real\n");
  ExpectError(c, {}, {"choice.yaml:1", "backend", "sim, hil"});
  // cross-key: the grasp must lie on the needle's body
  const std::string g = Write("grasp.yaml", "grasp:\n  arc_position_m: 0.0125\n");
  ExpectError(g, {}, {"grasp.yaml", "grasp.arc_position_m"});
  // against the URDF: home outside the joint limits
  const std::string h = Write("home.yaml", "robot:\n  q_home_rad: [0, 0, 1.5, 0, 0, 0]\n");
  const Scenario s = LoadScenario(h);
  try {
    Workcell::FromScenario(s, h);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("robot.q_home_rad"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("joint_3"), std::string::npos) << e.what();
  }
}

TEST_F(ScenarioFiles, UnknownKey) {
  const std::string p = Write("unknown.yaml", "seed: 1\nrobot:\n  repeatability: 1e-5\n");
  ExpectError(p, {}, {"unknown.yaml:3", "unknown key 'robot.repeatability'", "did you mean 'robot.repeatability_m'"});
  const std::string top = Write("top.yaml", "sed: 1\n");
  ExpectError(top, {}, {"top.yaml:1", "unknown key 'sed'"});
  // a key of 1,000 characters (found by fuzz_scenario: the "did you mean"
  // compared it with every key, over a second under the fuzzer): refused,
  // the key cut in the message
  const std::string long_key = Write("long.yaml", "seed: 1\noct:\n  " + std::string(1000, 'k') + ": 1\n");
  try {
    LoadScenario(long_key);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("long.yaml:3: unknown key 'oct.kkkk"), std::string::npos) << msg;
    EXPECT_NE(msg.find("...'"), std::string::npos) << msg;
    EXPECT_LT(msg.size(), 300u) << msg;
  }
}

TEST_F(ScenarioFiles, DottedAndDuplicateKeysAreRefused) {
  // a dotted key passed as the leaf's path and was never applied
  const std::string dotted = Write("dotted.yaml", "seed: 1\noct.sweep.k_samples: .nan\n");
  ExpectError(dotted, {}, {"dotted.yaml:2", "oct.sweep.k_samples", "may not contain '.'"});
  const std::string nested = Write("nested.yaml", "oct:\n  sweep.k_samples: 4096\n");
  ExpectError(nested, {}, {"nested.yaml:2", "sweep.k_samples", "may not contain '.'"});
  // the first of two was read
  const std::string twice = Write("twice.yaml", "seed: 1\nrobot:\n  repeatability_m: 1e-5\n  repeatability_m: 2e-5\n");
  ExpectError(twice, {}, {"twice.yaml:4", "robot.repeatability_m", "appears twice", "line 3"});
  const std::string top = Write("top_twice.yaml", "seed: 1\nseed: 2\n");
  ExpectError(top, {}, {"top_twice.yaml:2", "'seed' appears twice"});
}

TEST_F(ScenarioFiles, MalformedTextsTheYamlParserMisreadsAreRefusedAtOnce) {
  // a leading ',' (found by fuzz_scenario): the parser's own loop over
  // documents never ended; read alone, the document is nothing and the keys
  // after it were lost
  const std::string comma = Write("comma.yaml", ",seed: 3\noct:\n  sweep:\n    k_samples: 1024\n");
  ExpectError(comma, {}, {"comma.yaml:1", "malformed YAML"});
  const std::string lone = Write("lone.yaml", ",\n");
  ExpectError(lone, {}, {"lone.yaml", "malformed YAML"});
  // comments and document markers alone are an empty scenario: all defaults
  const std::string empty = Write("empty.yaml", "# nothing here\n---\n...\n");
  EXPECT_EQ(LoadScenario(empty).seed, Scenario().seed);
  // and a file far larger than any scenario is refused before it is parsed
  const std::string big = Write("big.yaml", "seed: 1\n" + std::string(2u << 20, '#') + "\n");
  ExpectError(big, {}, {"big.yaml", "bytes", "at most"});
}

TEST_F(ScenarioFiles, OneDocumentFromARegularFile) {
  // the second document was ignored
  const std::string two = Write("two.yaml", "seed: 1\n---\nseed: 2\n");
  ExpectError(two, {}, {"two.yaml", "more than one YAML document", "one document"});
  // a FIFO blocked the load
  const std::string fifo = (dir / "fifo.yaml").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  ExpectError(fifo, {}, {"fifo.yaml", "not a regular file"});
  ExpectError(dir.string(), {}, {"not a regular file"});
  // a name longer than the system takes: the file named, not a bare filesystem error
  const std::string long_name = (dir / (std::string(300, 'a') + ".yaml")).string();
  ExpectError(long_name, {}, {long_name + ": cannot read scenario file (File name too long)"});
}

TEST_F(ScenarioFiles, OverridesApplyAndAreChecked) {
  const std::string p = Write("o.yaml", "seed: 1\n");
  const Scenario s = LoadScenario(p, {{"seed", "7"}, {"robot.X_LW.xyz_m", "[0.1, 0.2, 0.0]"}, {"ik.max_restarts", "3"}});
  EXPECT_EQ(s.seed, 7u);
  EXPECT_DOUBLE_EQ(s.robot.X_LW.xyz_m.y(), 0.2);
  EXPECT_EQ(s.ik.max_restarts, 3);
  ExpectError(p, {{"robot.bogus", "1"}}, {"--set robot.bogus=1", "unknown key"});
  ExpectError(p, {{"needle.width_m", "abc"}}, {"--set needle.width_m=abc", "needle.width_m", "expected a number"});
  EXPECT_THROW(ParseOverride("seed"), std::runtime_error);
  EXPECT_EQ(ParseOverride("a.b=[1, 2]").second, "[1, 2]");
}

TEST_F(ScenarioFiles, ResolvedScenarioRoundTripsExactly) {
  Scenario s;
  s.seed = 12345;
  s.robot.repeatability_m = (0.1 + 0.2) * 1e-5;  // no short decimal reads back as this double
  s.oct.samples = {400, 1327, 300};
  s.collision.allow_needle_in_tissue = true;
  s.robot.X_LW.rpy_rad = {0.1, -0.2, 1.0 / 3.0};
  const std::string p = (dir / "resolved.yaml").string();
  WriteScenario(s, p, "made by a test\nsecond line");
  const Scenario r = LoadScenario(p);
  EXPECT_EQ(ScenarioToYaml(r), ScenarioToYaml(s));
  EXPECT_EQ(r.robot.repeatability_m, s.robot.repeatability_m);
  EXPECT_EQ(r.robot.X_LW.rpy_rad, s.robot.X_LW.rpy_rad);
  EXPECT_EQ(r.oct.samples, s.oct.samples);
  EXPECT_TRUE(r.collision.allow_needle_in_tissue);
}

TEST_F(ScenarioFiles, EveryKeyIsListedWithItsMeaning) {
  const auto keys = ScenarioKeys();
  EXPECT_GT(keys.size(), 40u);
  for (const auto& [k, d] : keys) EXPECT_FALSE(d.empty()) << k;
}

}  // namespace
}  // namespace octsuture

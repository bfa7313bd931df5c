// Campaign files: the grid, the trials' seeds and scenarios, and every kind
// of bad file refused with the file and the key named.
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "octsuture/campaign.h"

namespace octsuture {
namespace {

const std::string kBase = OCTSUTURE_SOURCE_DIR "/scenarios/default.yaml";

// a campaign file in a fresh temporary folder
std::string Write(const std::string& name, const std::string& text) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "octsuture_campaign_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

std::string Header(const std::string& base = kBase) {
  return "name: grid\nbase: " + base + "\nseed: 7\ntrials_per_cell: 3\n";
}

// the error LoadCampaign throws ("" if none)
std::string ErrorOf(const std::string& path) {
  try {
    (void)LoadCampaign(path);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Campaign, AxesCrossIntoCellsWithTheirOwnSeedsAndScenarios) {
  const std::string path = Write("grid.yaml", Header() +
                                                  "set:\n  calibration.views: 6\n"
                                                  "axes:\n  tissue.material: [phantom, porcine_skin]\n"
                                                  "  grasp.error.arc_position_m: [0, 0.5e-3]\n");
  const Campaign c = LoadCampaign(path);
  ASSERT_EQ(c.cells(), 4);
  EXPECT_EQ(c.trials(), 12);
  EXPECT_EQ(c.CellLabel(0), "tissue.material=phantom, grasp.error.arc_position_m=0");
  EXPECT_EQ(c.CellLabel(3), "tissue.material=porcine_skin, grasp.error.arc_position_m=0.5e-3");
  EXPECT_EQ(c.CellValues(2), (std::vector<int>{1, 0}));  // the first axis slowest
  std::set<std::uint64_t> seeds;
  for (int cell = 0; cell < c.cells(); ++cell)
    for (int i = 0; i < c.TrialsIn(cell); ++i) {
      const std::uint64_t s = c.TrialSeed(cell, i);
      EXPECT_LE(s, 0x7fffffffffffffffULL);
      seeds.insert(s);
      EXPECT_EQ(s, LoadCampaign(path).TrialSeed(cell, i));  // a function of the campaign alone
    }
  EXPECT_EQ(seeds.size(), 12u);
  const Scenario s = c.TrialScenario(3, 2);
  EXPECT_EQ(s.tissue.material, "porcine_skin");
  EXPECT_DOUBLE_EQ(s.grasp.error.arc_position_m, 0.5e-3);
  EXPECT_EQ(s.calibration.views, 6);
  EXPECT_EQ(s.seed, c.TrialSeed(3, 2));
  // another campaign seed, other trial seeds
  const Campaign other = LoadCampaign(Write("grid_seed8.yaml", "name: grid\nbase: " + kBase + "\nseed: 8\ntrials_per_cell: 3\n"));
  EXPECT_NE(other.TrialSeed(0, 0), c.TrialSeed(0, 0));
}

// a named axis: each variant a set of keys, after `set` (a variant's value
// wins), crossed with the keys' axes like any axis
TEST(Campaign, ANamedAxisCrossesVariantsEachSettingItsKeys) {
  const std::string path = Write("named.yaml", Header() +
                                                   "set:\n  errors.grasp: false\n  errors.repeatability: false\n"
                                                   "axes:\n  tissue.material: [phantom, porcine_skin]\n"
                                                   "  sources:\n    none: {}\n"
                                                   "    grasp: {errors.grasp: true, grasp.error.arc_position_m: 2.0e-3}\n"
                                                   "    repeat: {errors.repeatability: true}\n");
  const Campaign c = LoadCampaign(path);
  ASSERT_EQ(c.cells(), 6);
  ASSERT_TRUE(c.axes[1].named());
  EXPECT_FALSE(c.axes[0].named());
  EXPECT_EQ(c.CellLabel(4), "tissue.material=porcine_skin, sources=grasp");
  const Scenario none = c.TrialScenario(0, 0), grasp = c.TrialScenario(4, 1), repeat = c.TrialScenario(2, 0);
  EXPECT_FALSE(none.errors.grasp);
  EXPECT_FALSE(none.errors.repeatability);
  EXPECT_EQ(none.tissue.material, "phantom");
  EXPECT_TRUE(grasp.errors.grasp);
  EXPECT_DOUBLE_EQ(grasp.grasp.error.arc_position_m, 2.0e-3);
  EXPECT_FALSE(grasp.errors.repeatability);
  EXPECT_EQ(grasp.tissue.material, "porcine_skin");
  EXPECT_EQ(grasp.seed, c.TrialSeed(4, 1));
  EXPECT_FALSE(repeat.errors.grasp);
  EXPECT_TRUE(repeat.errors.repeatability);
  EXPECT_DOUBLE_EQ(none.grasp.error.arc_position_m, Scenario().grasp.error.arc_position_m);
}

// common_seeds: trial i of cells that differ only along the listed axes
// shares its seed (and so its wound and every draw); the other axes still
// part the seeds
TEST(Campaign, CommonSeedsPairTheTrialsAcrossTheirAxes) {
  const std::string text = Header() +
                           "axes:\n  tissue.material: [phantom, porcine_skin]\n"
                           "  sources:\n    none: {errors.grasp: false}\n    grasp: {errors.grasp: true}\n"
                           "wounds:\n  random: true\n";
  const Campaign paired = LoadCampaign(Write("paired.yaml", text + "common_seeds: [sources]\n"));
  const Campaign apart = LoadCampaign(Write("apart.yaml", text));
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(paired.TrialSeed(0, i), paired.TrialSeed(1, i));  // phantom: none and grasp
    EXPECT_EQ(paired.TrialSeed(2, i), paired.TrialSeed(3, i));  // porcine skin
    EXPECT_NE(paired.TrialSeed(0, i), paired.TrialSeed(2, i));  // the materials apart
    EXPECT_EQ(paired.TrialScenario(1, i).wound.width_m, paired.TrialScenario(0, i).wound.width_m);
    EXPECT_FALSE(paired.TrialScenario(0, i).errors.grasp);
    EXPECT_TRUE(paired.TrialScenario(1, i).errors.grasp);
    EXPECT_NE(apart.TrialSeed(0, i), apart.TrialSeed(1, i));   // without it, every cell its own
    EXPECT_EQ(apart.TrialSeed(0, i), paired.TrialSeed(0, i));  // (the first value's cells as before)
  }
  EXPECT_NE(ErrorOf(Write("paired_bad.yaml", text + "common_seeds: [source]\n")).find("names no axis of this campaign: 'source'"),
            std::string::npos);
}

// the paper's 12 phantom and 13 porcine-skin trials: a count per cell
TEST(Campaign, TrialsPerCellMayDifferByCell) {
  const Campaign c = LoadCampaign(Write("per_cell.yaml", "name: paper\nbase: " + kBase +
                                                            "\nseed: 3\ntrials_per_cell: [12, 13]\n"
                                                            "axes:\n  tissue.material: [phantom, porcine_skin]\n"));
  EXPECT_EQ(c.TrialsIn(0), 12);
  EXPECT_EQ(c.TrialsIn(1), 13);
  EXPECT_EQ(c.trials(), 25);
  EXPECT_EQ(c.TrialNumber(1, 0), 12);
  EXPECT_EQ(c.TrialNumber(1, 12), 24);
  EXPECT_EQ(c.TrialScenario(1, 12).tissue.material, "porcine_skin");
  EXPECT_THROW((void)c.TrialScenario(0, 12), std::out_of_range);
}

TEST(Campaign, RandomWoundsAreDrawnInTheirRangesFromTheTrialsSeed) {
  const std::string path = Write("wounds.yaml", Header() +
                                                    "wounds:\n  random: true\n  shapes: [v, notch]\n"
                                                    "  width_m: [3.0e-3, 4.0e-3]\n  depth_m: [1.5e-3, 2.0e-3]\n"
                                                    "  tilt_rad: 0.1\n");
  const Campaign c = LoadCampaign(path);
  std::set<std::string> shapes;
  for (int i = 0; i < c.TrialsIn(0); ++i) {
    const Scenario s = c.TrialScenario(0, i);
    shapes.insert(s.wound.shape);
    EXPECT_TRUE(s.wound.shape == "v" || s.wound.shape == "notch") << s.wound.shape;
    EXPECT_GE(s.wound.width_m, 3.0e-3);
    EXPECT_LE(s.wound.width_m, 4.0e-3);
    EXPECT_GE(s.wound.depth_m, 1.5e-3);
    EXPECT_LE(s.wound.depth_m, 2.0e-3);
    EXPECT_LE(std::abs(s.scene.tissue_block.rpy_rad.x()), 0.1);
    EXPECT_LE(std::abs(s.scene.tissue_block.rpy_rad.y()), 0.1);
    const Scenario again = c.TrialScenario(0, i);
    EXPECT_EQ(again.wound.width_m, s.wound.width_m);
    EXPECT_EQ(again.scene.tissue_block.rpy_rad, s.scene.tissue_block.rpy_rad);
  }
}

// each bad file: refused, naming the file and the key
struct Bad {
  const char* what;
  std::string text;
  std::vector<std::string> says;  // the error holds each
};

TEST(Campaign, BadFilesAreRefusedNamingTheFileAndTheKey) {
  const std::vector<Bad> cases = {
      {"unknown key", Header() + "trails: 3\n", {"bad_0.yaml:5", "unknown key 'trails'"}},
      {"misspelt key", "name: grid\nbase: " + kBase + "\nseed: 7\ntrials_per_cel: 3\n",
       {"bad_1.yaml:4", "unknown key 'trials_per_cel'", "did you mean 'trials_per_cell'"}},
      {"empty axis", Header() + "axes:\n  tissue.material: []\n",
       {"bad_2.yaml:6", "axes.tissue.material", "at least one value"}},
      {"axis over no key", Header() + "axes:\n  tissue.materail: [phantom]\n",
       {"bad_3.yaml:6", "no scenario has the key 'tissue.materail'", "did you mean 'tissue.material'"}},
      {"out-of-range value", Header() + "axes:\n  robot.repeatability_m: [1e-5, -2e-5]\n",
       {"bad_4.yaml:6", "axes.robot.repeatability_m[1]", "robot.repeatability_m"}},
      {"value of a wrong type", Header() + "axes:\n  tissue.material: [phantom, 12]\n",
       {"bad_5.yaml:6", "axes.tissue.material[1]", "tissue.material"}},
      {"base that does not load", Header("/nonexistent/scenario.yaml"),
       {"bad_6.yaml:2", "key 'base'", "the base scenario does not load", "/nonexistent/scenario.yaml"}},
      {"trials out of range", "name: grid\nbase: " + kBase + "\nseed: 7\ntrials_per_cell: 0\n",
       {"bad_7.yaml:4", "trials_per_cell", "[1, 100000]"}},
      {"axis not a list", Header() + "axes:\n  tissue.material: phantom\n",
       {"bad_8.yaml:6", "axes.tissue.material", "expected a list"}},
      {"key both fixed and an axis", Header() + "set:\n  tissue.material: phantom\naxes:\n  tissue.material: [phantom]\n",
       {"bad_9.yaml:8", "also under 'set'"}},
      {"the seed as an axis", Header() + "axes:\n  seed: [1, 2]\n", {"bad_10.yaml:6", "axes.seed"}},
      {"missing key", "name: grid\nbase: " + kBase + "\nseed: 7\n", {"bad_11.yaml", "'trials_per_cell' is missing"}},
      {"bad wound range", Header() + "wounds:\n  random: true\n  width_m: [4e-3, 3e-3]\n",
       {"bad_12.yaml:7", "wounds.width_m", "low end exceeds"}},
      {"too many cells", Header() + "axes:\n  robot.repeatability_m: [" + [] {
         std::string v;
         for (int i = 0; i < 17; ++i) v += (i ? ", " : "") + std::to_string(i) + "e-6";
         return v;
       }() + "]\n  grasp.error.arc_position_m: [" + [] {
         std::string v;
         for (int i = 0; i < 17; ++i) v += (i ? ", " : "") + std::to_string(i) + "e-5";
         return v;
       }() + "]\n",
       {"bad_13.yaml:7", "289 cells", "at most 256"}},
      {"a count per cell for other cells", "name: grid\nbase: " + kBase + "\nseed: 7\ntrials_per_cell: [3, 4, 5]\n"
                                            "axes:\n  tissue.material: [phantom, porcine_skin]\n",
       {"bad_14.yaml:4", "trials_per_cell", "3 counts for 2 cells"}},
      {"named axis under a scenario key's name", Header() + "axes:\n  tissue.material:\n    soft: {}\n",
       {"bad_15.yaml:6", "axes.tissue.material", "no scenario key"}},
      {"variant setting no key", Header() + "axes:\n  sources:\n    a: {errors.graps: false}\n",
       {"bad_16.yaml:7", "axes.sources.a", "no scenario has the key 'errors.graps'", "did you mean 'errors.grasp'"}},
      {"variant setting an axis's key", Header() + "axes:\n  tissue.material: [phantom]\n  sources:\n"
                                         "    a: {tissue.material: porcine_skin}\n",
       {"bad_17.yaml:7", "axes.sources", "sets tissue.material, which the axis axes.tissue.material also sets"}},
      {"variant's value out of range", Header() + "axes:\n  sources:\n    a: {robot.repeatability_m: -1}\n",
       {"bad_18.yaml:7", "axes.sources.a.robot.repeatability_m"}},
      {"variant not a map", Header() + "axes:\n  sources:\n    a: [1, 2]\n",
       {"bad_19.yaml:7", "axes.sources.a", "expected a map"}},
      {"two named axes setting one key", Header() + "axes:\n  a:\n    x: {errors.grasp: true}\n  b:\n    y: {errors.grasp: false}\n",
       {"bad_20.yaml:8", "axes.b", "sets errors.grasp, which the named axis axes.a also sets"}},
      {"variant setting a drawn wound's key", Header() + "axes:\n  sources:\n    a: {wound.depth_m: 2.0e-3}\n"
                                              "wounds:\n  random: true\n",
       {"bad_21.yaml:9", "wounds.random", "draws wound.depth_m, which the variant axes.sources.a sets"}},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const std::string path = Write("bad_" + std::to_string(i) + ".yaml", cases[i].text);
    const std::string e = ErrorOf(path);
    ASSERT_FALSE(e.empty()) << cases[i].what << ": accepted";
    for (const std::string& s : cases[i].says) EXPECT_NE(e.find(s), std::string::npos) << cases[i].what << ": " << e;
  }
}

}  // namespace
}  // namespace octsuture

// The forecast JSON file: exact round trips and one-line errors for malformed input.
#include "jp/eval/forecast_json.h"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "support/shared_dir.h"

namespace jp::eval {
namespace {

Forecast random_forecast(std::mt19937_64& rng, std::string id, int num_actors, int num_worlds,
                         bool with_gt) {
  std::vector<std::string> ids;
  for (int a = 0; a < num_actors; ++a) ids.push_back(std::to_string(100000 + a));
  ids[0] = "focal \"quoted\"\\";  // needs escaping
  Forecast f = make_forecast(std::move(id), ids, num_worlds, kNumFutureSteps, with_gt);
  std::uniform_real_distribution<double> coordinate(-5000.0, 5000.0);
  for (double& v : f.pred_W) v = coordinate(rng);
  std::uniform_real_distribution<double> unit(0.01, 1.0);
  double sum = 0.0;
  for (double& p : f.probs) sum += (p = unit(rng));
  for (double& p : f.probs) p /= sum;
  if (with_gt) {
    for (double& v : f.gt->positions_W) v = coordinate(rng);
    for (int t = 40; t < kNumFutureSteps; ++t) {
      f.gt->valid[t] = 0;  // focal unobserved from step 40 on
      f.gt->positions_W[2 * t] = 0.0;
      f.gt->positions_W[2 * t + 1] = 0.0;
    }
  }
  return f;
}

void expect_equal(const Forecast& a, const Forecast& b) {
  EXPECT_EQ(a.scenario_id, b.scenario_id);
  EXPECT_EQ(a.track_ids, b.track_ids);
  EXPECT_EQ(a.num_worlds, b.num_worlds);
  EXPECT_EQ(a.num_steps, b.num_steps);
  EXPECT_EQ(a.pred_W, b.pred_W);  // bit-exact
  EXPECT_EQ(a.probs, b.probs);
  ASSERT_EQ(a.gt.has_value(), b.gt.has_value());
  if (a.gt) {
    EXPECT_EQ(a.gt->positions_W, b.gt->positions_W);
    EXPECT_EQ(a.gt->valid, b.gt->valid);
  }
}

TEST(ForecastJson, RoundTripIsExact) {
  std::mt19937_64 rng(7);
  std::vector<Forecast> forecasts = {random_forecast(rng, "s0", 3, 6, true),
                                     random_forecast(rng, "s1", 1, 6, false),
                                     random_forecast(rng, "s2", 12, 2, true)};
  const auto path = jp::testing::make_temp_dir("jp-forecast-json") / "forecasts.json";
  ASSERT_TRUE(write_forecasts_json(path, forecasts).is_ok());
  const Expected<std::vector<Forecast>> read = read_forecasts_json(path);
  ASSERT_TRUE(read.has_value()) << read.error();
  ASSERT_EQ(read->size(), forecasts.size());
  for (size_t i = 0; i < forecasts.size(); ++i) expect_equal((*read)[i], forecasts[i]);
}

TEST(ForecastJson, AcceptsTheScenariosWrapperAndIntegerTrackIds) {
  std::string pred = "[";
  for (int t = 0; t < 3; ++t) pred += std::string(t ? "," : "") + "[" + std::to_string(t) + ",0.5]";
  pred += "]";
  const std::string text =
      "{\"scenarios\": [{\"scenario_id\": \"x\", \"track_ids\": [42], \"probs\": [1], "
      "\"pred\": [[" +
      pred + "]], \"extra\": 1}]}";
  ForecastReadOptions options;
  options.num_steps = 3;
  const Expected<std::vector<Forecast>> read = parse_forecasts_json(text, "f.json", options);
  ASSERT_TRUE(read.has_value()) << read.error();
  ASSERT_EQ(read->size(), 1u);
  EXPECT_EQ((*read)[0].track_ids, std::vector<std::string>{"42"});
  EXPECT_EQ((*read)[0].pred_W, (std::vector<double>{0, 0.5, 1, 0.5, 2, 0.5}));
  EXPECT_FALSE((*read)[0].gt.has_value());
}

// A valid one-scenario document with T = 2, A = 2, K = 2 to mutate.
std::string doc(
    const std::string& probs = "[0.25, 0.75]",
    const std::string& pred = "[[[[0,0],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]",
    const std::string& extra = "", const std::string& tracks = "[\"a\", \"b\"]") {
  return "[{\"scenario_id\": \"sc\", \"track_ids\": " + tracks + ", \"probs\": " + probs +
         ", \"pred\": " + pred + extra + "}]";
}

std::string error_of(const std::string& text, ForecastReadOptions options = {}) {
  options.num_steps = 2;
  const Expected<std::vector<Forecast>> read = parse_forecasts_json(text, "f.json", options);
  if (read.has_value()) return "<no error>";
  EXPECT_EQ(read.error().find('\n'), std::string::npos) << "not one line: " << read.error();
  EXPECT_EQ(read.error().rfind("f.json: ", 0), 0u) << read.error();
  return read.error();
}

TEST(ForecastJson, ValidDocumentParses) { EXPECT_EQ(error_of(doc()), "<no error>"); }

TEST(ForecastJson, MalformedInputGivesOneLineErrors) {
  struct Case {
    std::string text;
    std::string expected;
  };
  const std::string pred_t1 = "[[[[0,0]],[[2,2]]],[[[0,0]],[[2,2]]]]";
  const std::string pred_k1 = "[[[[0,0],[1,1]],[[2,2],[3,3]]]]";
  const std::string pred_a1 = "[[[[0,0],[1,1]]],[[[0,0],[1,1]]]]";
  const std::string pred_xyz = "[[[[0,0,0],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]";
  const std::string pred_str = "[[[[0,\"0\"],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]";
  const std::string pred_nan = "[[[[0,NaN],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]";
  const std::string pred_big = "[[[[0,1e300],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]";
  const std::vector<Case> cases = {
      {"[", "f.json: invalid JSON: "},
      {"{\"a\": 1}", "f.json: expected a list of scenario forecasts (or {\"scenarios\": [...]})"},
      {"3", "f.json: expected a list of scenario forecasts at the top level"},
      {"[3]", "f.json: [0]: expected an object"},
      {"[{\"track_ids\": []}]", "f.json: [0]: missing key 'scenario_id'"},
      {"[{\"scenario_id\": \"sc\"}]", "f.json: [0] (scenario 'sc'): missing key 'track_ids'"},
      {"[{\"scenario_id\": \"sc\", \"track_ids\": [\"a\"], \"probs\": [1]}]",
       "f.json: [0] (scenario 'sc'): missing key 'pred'"},
      {doc("[0.25, 0.75]", pred_t1),
       "f.json: [0] (scenario 'sc'): pred[0][0]: expected 2 steps, got 1"},
      {doc("[0.25, 0.75]", pred_k1),
       "f.json: [0] (scenario 'sc'): pred: expected 2 worlds (one per probability), got 1"},
      {doc("[0.25, 0.75]", pred_a1),
       "f.json: [0] (scenario 'sc'): pred[0]: expected 2 actors (one per track id), got 1"},
      {doc("[0.25, 0.75]", pred_xyz),
       "f.json: [0] (scenario 'sc'): pred[0][0][0]: expected 2 coordinates [x, y], got 3"},
      {doc("[0.25, 0.75]", pred_str),
       "f.json: [0] (scenario 'sc'): pred[0][0][0][1]: expected a number"},
      {doc("[0.25, 0.75]", pred_nan), "f.json: invalid JSON: NaN or Infinity is not a JSON number"},
      {doc("[0.25, 0.75]", pred_big),
       "f.json: [0] (scenario 'sc'): pred[0][0][0][1]: coordinate 1e+300 exceeds the bound of 1e9 "
       "m"},
      {doc("[0.5, 0.75]"), "f.json: [0] (scenario 'sc'): probs: probabilities sum to 1.25, not 1"},
      {doc("[1.25, -0.25]"),
       "f.json: [0] (scenario 'sc'): probs[0]: probability 1.25 outside [0, 1]"},
      {doc("[0.5, \"0.5\"]"), "f.json: [0] (scenario 'sc'): probs[1]: expected a finite number"},
      {doc("[]"), "f.json: [0] (scenario 'sc'): probs: expected at least one world probability"},
      {doc("[0.25, 0.75]", "[[[[0,0],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]", "",
           "[\"a\", \"a\"]"),
       "f.json: [0] (scenario 'sc'): track_ids[1]: duplicate track id 'a'"},
      {doc("[0.25, 0.75]", "[[[[0,0],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]", "",
           "[\"a\", \"\"]"),
       "f.json: [0] (scenario 'sc'): track_ids[1]: empty track id"},
      {doc("[0.25, 0.75]", "[[[[0,0],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]",
           ", \"gt\": [[[0,0],null]]"),
       "f.json: [0] (scenario 'sc'): gt: expected 2 actors (one per track id), got 1"},
      {doc("[0.25, 0.75]", "[[[[0,0],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]",
           ", \"gt\": [[[0,0],null],[[0,0]]]"),
       "f.json: [0] (scenario 'sc'): gt[1]: expected 2 steps, got 1"},
      {"[" + doc().substr(1, doc().size() - 2) + "," + doc().substr(1),
       "f.json: [1]: duplicate scenario 'sc'"},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(error_of(c.text).substr(0, c.expected.size()), c.expected) << c.text;
  }
  ForecastReadOptions six;
  six.num_worlds = 6;
  EXPECT_EQ(error_of(doc(), six),
            "f.json: [0] (scenario 'sc'): probs: expected K = 6 worlds, got 2");
  ForecastReadOptions with_gt;
  with_gt.require_gt = true;
  EXPECT_EQ(error_of(doc(), with_gt), "f.json: [0] (scenario 'sc'): missing key 'gt'");
}

TEST(ForecastJson, NullGroundTruthStepsAreInvalidSteps) {
  const std::string text =
      doc("[0.25, 0.75]", "[[[[0,0],[1,1]],[[2,2],[3,3]]],[[[0,0],[1,1]],[[2,2],[3,3]]]]",
          ", \"gt\": [[[0,0],null],[[5,6],[7,8]]]");
  ForecastReadOptions options;
  options.num_steps = 2;
  const Expected<std::vector<Forecast>> read = parse_forecasts_json(text, "f.json", options);
  ASSERT_TRUE(read.has_value()) << read.error();
  const Forecast& f = (*read)[0];
  ASSERT_TRUE(f.gt.has_value());
  EXPECT_EQ(f.gt->valid, (std::vector<uint8_t>{1, 0, 1, 1}));
  EXPECT_EQ(f.gt->positions_W, (std::vector<double>{0, 0, 0, 0, 5, 6, 7, 8}));
  EXPECT_EQ(f.trajectory(1, 1)[3], 3.0);
}

TEST(ForecastJson, MissingFileNamesThePath) {
  const Expected<std::vector<Forecast>> read = read_forecasts_json("no/such/forecasts.json");
  ASSERT_FALSE(read.has_value());
  EXPECT_NE(read.error().find("no/such/forecasts.json"), std::string::npos) << read.error();
}

}  // namespace
}  // namespace jp::eval

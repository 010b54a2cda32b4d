// The per-epoch record of a training run and its one codec (metrics.jsonl lines, metrics.csv rows).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include "jp/eval/run_record.h"

namespace jp::eval {
namespace {

// Every field a different value, each exact in binary and short in decimal.
RunRecord validated_record() {
  RunRecord r;
  r.epoch = 2;
  r.lr = 0.0005;
  r.train_loss = 3.5;
  r.train_cls = 0.75;
  r.train_reg = 2.25;
  r.train_yaw = 0.125;
  r.train_kl = 0.375;
  r.train_scenes = 64;
  r.train_seconds = 12.5;
  r.validated = true;
  r.val_loss = 4.5;
  r.val_cls = 0.875;
  r.val_reg = 3.25;
  r.val_yaw = 0.0625;
  r.val_kl = 0.3125;
  r.val.num_scenes = 16;
  r.val.minade_1 = 2.5;
  r.val.minfde_1 = 5.25;
  r.val.mr_1 = 0.5;
  r.val.brier_fde_1 = 5.75;
  r.val.minade_k = 1.5;
  r.val.minfde_k = 2.75;
  r.val.mr_k = 0.25;
  r.val.brier_fde_k = 3.125;
  r.best = true;
  return r;
}

void expect_same(const RunRecord& a, const RunRecord& b) {
  EXPECT_EQ(a.epoch, b.epoch);
  EXPECT_EQ(a.lr, b.lr);
  EXPECT_EQ(a.train_loss, b.train_loss);
  EXPECT_EQ(a.train_cls, b.train_cls);
  EXPECT_EQ(a.train_reg, b.train_reg);
  EXPECT_EQ(a.train_yaw, b.train_yaw);
  EXPECT_EQ(a.train_kl, b.train_kl);
  EXPECT_EQ(a.train_scenes, b.train_scenes);
  EXPECT_EQ(a.train_seconds, b.train_seconds);
  EXPECT_EQ(a.validated, b.validated);
  EXPECT_EQ(a.val_loss, b.val_loss);
  EXPECT_EQ(a.val_cls, b.val_cls);
  EXPECT_EQ(a.val_reg, b.val_reg);
  EXPECT_EQ(a.val_yaw, b.val_yaw);
  EXPECT_EQ(a.val_kl, b.val_kl);
  EXPECT_EQ(a.val.num_scenes, b.val.num_scenes);
  EXPECT_EQ(a.val.minade_1, b.val.minade_1);
  EXPECT_EQ(a.val.minfde_1, b.val.minfde_1);
  EXPECT_EQ(a.val.mr_1, b.val.mr_1);
  EXPECT_EQ(a.val.brier_fde_1, b.val.brier_fde_1);
  EXPECT_EQ(a.val.minade_k, b.val.minade_k);
  EXPECT_EQ(a.val.minfde_k, b.val.minfde_k);
  EXPECT_EQ(a.val.mr_k, b.val.mr_k);
  EXPECT_EQ(a.val.brier_fde_k, b.val.brier_fde_k);
  EXPECT_EQ(a.best, b.best);
}

// The lines the trainer has always written (existing run folders must still read, and new ones
// must look the same).
constexpr char kValidatedLine[] =
    "{\"epoch\":3,\"lr\":0.0005,\"train_loss\":3.5,\"train_cls\":0.75,\"train_reg\":2.25,"
    "\"train_yaw\":0.125,\"train_kl\":0.375,\"train_scenes\":64,\"train_seconds\":12.5,"
    "\"validated\":true,\"val_loss\":4.5,\"val_cls\":0.875,\"val_reg\":3.25,\"val_yaw\":0.0625,"
    "\"val_kl\":0.3125,\"val_scenes\":16,\"val_minade_1\":2.5,\"val_minfde_1\":5.25,"
    "\"val_mr_1\":0.5,\"val_brier_fde_1\":5.75,\"val_minade_k\":1.5,\"val_minfde_k\":2.75,"
    "\"val_mr_k\":0.25,\"val_brier_fde_k\":3.125,\"best\":true}";
constexpr char kCsvHeader[] =
    "epoch,lr,train_loss,train_cls,train_reg,train_yaw,train_kl,train_scenes,train_seconds,"
    "val_loss,val_cls,val_reg,val_yaw,val_kl,val_scenes,val_minade_1,val_minfde_1,val_mr_1,"
    "val_brier_fde_1,val_minade_k,val_minfde_k,val_mr_k,val_brier_fde_k,best\n";

TEST(RunRecord, WritesTheTrainersFormat) {
  EXPECT_EQ(to_json_line(validated_record()), kValidatedLine);
  EXPECT_EQ(run_record_csv_header(), kCsvHeader);
  EXPECT_EQ(to_csv_row(validated_record()),
            "3,0.0005,3.5,0.75,2.25,0.125,0.375,64,12.500,4.5,0.875,3.25,0.0625,0.3125,16,2.5,"
            "5.25,0.5,5.75,1.5,2.75,0.25,3.125,1\n");
  RunRecord plain = validated_record();
  plain.validated = false;
  plain.best = false;
  EXPECT_EQ(to_json_line(plain),
            "{\"epoch\":3,\"lr\":0.0005,\"train_loss\":3.5,\"train_cls\":0.75,\"train_reg\":2.25,"
            "\"train_yaw\":0.125,\"train_kl\":0.375,\"train_scenes\":64,\"train_seconds\":12.5,"
            "\"validated\":false,\"best\":false}");
  EXPECT_EQ(to_csv_row(plain), "3,0.0005,3.5,0.75,2.25,0.125,0.375,64,12.500,,,,,,,,,,,,,,,0\n");
}

TEST(RunRecord, RoundTripsEveryField) {
  const RunRecord original = validated_record();
  const auto parsed = parse_run_record(to_json_line(original));
  ASSERT_TRUE(parsed) << parsed.error();
  expect_same(*parsed, original);
  const auto from_file = parse_run_record(kValidatedLine);
  ASSERT_TRUE(from_file) << from_file.error();
  expect_same(*from_file, original);

  RunRecord plain;  // not validated: the val_* fields stay at their defaults
  plain.epoch = 0;
  plain.lr = 0.001;
  plain.train_loss = 1.0;
  const auto back = parse_run_record(to_json_line(plain));
  ASSERT_TRUE(back) << back.error();
  expect_same(*back, plain);
}

TEST(RunRecord, NanIsJsonNull) {
  RunRecord r = validated_record();
  r.val_loss = std::numeric_limits<double>::quiet_NaN();
  r.train_kl = std::numeric_limits<double>::quiet_NaN();
  const std::string line = to_json_line(r);
  EXPECT_NE(line.find("\"val_loss\":null"), std::string::npos) << line;
  EXPECT_NE(line.find("\"train_kl\":null"), std::string::npos) << line;
  const auto parsed = parse_run_record(line);
  ASSERT_TRUE(parsed) << parsed.error();
  EXPECT_TRUE(std::isnan(parsed->val_loss));
  EXPECT_TRUE(std::isnan(parsed->train_kl));
  EXPECT_EQ(parsed->val_cls, r.val_cls);
}

// The keys of a JSON line, in order.
std::vector<std::string> keys_of(const std::string& line) {
  std::vector<std::string> keys;
  const std::regex key("\"([a-z_0-9]+)\":");
  for (auto it = std::sregex_iterator(line.begin(), line.end(), key); it != std::sregex_iterator();
       ++it) {
    keys.push_back((*it)[1]);
  }
  return keys;
}

TEST(RunRecord, CsvHeaderMatchesTheJsonKeys) {
  std::vector<std::string> columns;
  std::string header = run_record_csv_header();
  ASSERT_EQ(header.back(), '\n');
  header.pop_back();
  for (size_t pos = 0;;) {
    const size_t comma = header.find(',', pos);
    columns.push_back(header.substr(pos, comma - pos));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  std::vector<std::string> keys = keys_of(to_json_line(validated_record()));
  std::erase(keys, std::string("validated"));  // JSON only: an empty val_* cell says it
  EXPECT_EQ(columns, keys);
  // Every row has a cell per column, validated or not.
  RunRecord plain;
  for (const RunRecord& r : {validated_record(), plain}) {
    const std::string row = to_csv_row(r);
    EXPECT_EQ(std::count(row.begin(), row.end(), ','), static_cast<long>(columns.size()) - 1);
  }
}

TEST(RunRecord, AMissingKeyIsNamed) {
  for (const std::string& key : keys_of(kValidatedLine)) {
    std::string line = kValidatedLine;
    const size_t at = line.find("\"" + key + "\":");
    const size_t comma = line.find(',', at);
    line.erase(at, (comma == std::string::npos ? line.size() - 1 : comma + 1) - at);
    if (line[line.size() - 2] == ',') line.erase(line.size() - 2, 1);  // "best" was last
    const auto parsed = parse_run_record(line);
    if (key == "train_kl" || key == "val_kl") {  // runs from before the ELBO: 0
      ASSERT_TRUE(parsed) << key << ": " << parsed.error();
      EXPECT_EQ(key == "train_kl" ? parsed->train_kl : parsed->val_kl, 0.0);
      continue;
    }
    ASSERT_FALSE(parsed) << "accepted without " << key << ": " << line;
    EXPECT_EQ(parsed.error(), "missing key '" + key + "'") << line;
  }
}

TEST(RunRecord, BadValuesNameTheCause) {
  const auto cause = [](std::string line, const std::string& from, const std::string& to) {
    line.replace(line.find(from), from.size(), to);
    const auto parsed = parse_run_record(line);
    return parsed ? std::string("accepted") : parsed.error();
  };
  EXPECT_EQ(cause(kValidatedLine, "\"epoch\":3", "\"epoch\":\"3\""), "'epoch' must be an integer");
  EXPECT_EQ(cause(kValidatedLine, "\"epoch\":3", "\"epoch\":0"),
            "'epoch' must be >= 1 (epochs count from 1)");
  EXPECT_EQ(cause(kValidatedLine, "\"lr\":0.0005", "\"lr\":true"), "'lr' must be a number");
  EXPECT_EQ(cause(kValidatedLine, "\"val_scenes\":16", "\"val_scenes\":16.5"),
            "'val_scenes' must be an integer");
  EXPECT_EQ(cause(kValidatedLine, "\"best\":true", "\"best\":1"), "'best' must be true or false");
  EXPECT_EQ(parse_run_record("[1, 2]").error(), "expected a JSON object");
  EXPECT_EQ(parse_run_record("{\"epoch\": 1,").error().rfind("not valid JSON", 0), 0u);
}

TEST(RunRecord, RecordsOfAFileNameLineAndCause) {
  const std::string good = kValidatedLine;
  const auto records = parse_run_records(good + "\n\n" + good + "\n", "run/metrics.jsonl");
  ASSERT_TRUE(records) << records.error();
  EXPECT_EQ(records->size(), 2u);
  const auto empty = parse_run_records("", "m.jsonl");
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->empty());
  const auto bad = parse_run_records(good + "\n \n{\"epoch\":", "m.jsonl");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().rfind("m.jsonl:3: not valid JSON", 0), 0u) << bad.error();
}

}  // namespace
}  // namespace jp::eval

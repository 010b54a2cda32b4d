// Data-parallel training through the binary (train/communicator.h, `jointpred launch`): two Gloo
// ranks on loopback train exactly what one process does when it accumulates the same slots of
// each step, resume continues a data-parallel run, a rank that dies makes the others stop with
// a clear message (no hang), and bad environments or flags get one-line errors.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "jp/serialize/checkpoint.h"
#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

namespace fs = std::filesystem;
using jp::testing::RunResult;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, "--log-level warn " + args);
}

// 12 training scenes, batch 5 per slot without drop_last: every epoch has a full step of 10
// scenes and a short one of 2, whose second slot is empty. Dropout and flips are on.
const std::vector<std::string> kTiny = {
    "--set", "model.d_embed=16",    "--set", "model.n_scene_layer=1", "--set", "model.n_scene_head=2",
    "--set", "run.batch_size=5",    "--set", "data.drop_last=false",  "--set", "run.threads=1",
    "--set", "run.val_batch_size=1"};

class DataParallel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(jp::testing::make_temp_dir("jp-dist"));
    const auto synth = run("synth --out " + (*dir_ / "data").string() +
                           " --scenarios 16 --seed 11 --splits train=0.75,val=0.25 --quiet");
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
    // Preprocess once; every run then reads the same caches.
    for (const char* split : {"train", "val"}) {
      const auto cached = run("preprocess --data " + (*dir_ / "data" / split).string() +
                              " --out " + (*dir_ / "cache" / split).string() + " --threads 1");
      ASSERT_EQ(cached.exit_code, 0) << cached.err;
    }
  }
  static fs::path* dir_;
  static std::string path(const std::string& name) { return (*dir_ / name).string(); }

  static std::vector<std::string> train_args(const std::string& out, int epochs,
                                             std::vector<std::string> extra = {},
                                             const std::string& config = "simpl_small.yaml") {
    std::vector<std::string> args = {"train", "--config",
                                     (jp::testing::source_dir() / "configs" / config).string(),
                                     "--data", path("cache"), "--out", path(out)};
    args.insert(args.end(), kTiny.begin(), kTiny.end());
    args.insert(args.end(), {"--set", "run.epochs=" + std::to_string(epochs)});
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  static std::string join(const std::vector<std::string>& words) {
    std::string text;
    for (const auto& w : words) text += " " + w;
    return text;
  }
};
fs::path* DataParallel::dir_ = nullptr;

jp::serialize::TrainingCheckpoint load(const std::string& path) {
  auto checkpoint = jp::serialize::load_checkpoint(path);
  EXPECT_TRUE(checkpoint) << checkpoint.error();
  return checkpoint ? *checkpoint : jp::serialize::TrainingCheckpoint{};
}

// The largest absolute difference over every parameter and Adam moment.
double max_difference(const jp::serialize::TrainingCheckpoint& a, const jp::serialize::TrainingCheckpoint& b) {
  EXPECT_EQ(a.model.size(), b.model.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(a.model.size(), b.model.size()); ++i) {
    EXPECT_EQ(a.model[i].first, b.model[i].first);
    worst = std::max(worst, (a.model[i].second - b.model[i].second).abs().max().item<double>());
  }
  EXPECT_EQ(a.optimizer.state.size(), b.optimizer.state.size());
  for (const auto& [index, state] : a.optimizer.state) {
    const auto& other = b.optimizer.state.at(index);
    worst = std::max(worst, (state.exp_avg - other.exp_avg).abs().max().item<double>());
    worst = std::max(worst, (state.exp_avg_sq - other.exp_avg_sq).abs().max().item<double>());
  }
  return worst;
}

std::vector<nlohmann::json> metrics(const std::string& run_dir) {
  std::ifstream in(run_dir + "/metrics.jsonl");
  std::vector<nlohmann::json> out;
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
  return out;
}

void expect_same_metrics(const std::string& a, const std::string& b) {
  const auto ma = metrics(a), mb = metrics(b);
  ASSERT_EQ(ma.size(), mb.size());
  for (size_t e = 0; e < ma.size(); ++e) {
    for (const char* key : {"train_loss", "train_reg", "val_loss", "val_minfde_k", "val_brier_fde_k"}) {
      EXPECT_NEAR(ma[e][key].get<double>(), mb[e][key].get<double>(),
                  1e-5 * (1 + std::abs(ma[e][key].get<double>())))
          << key << " epoch " << e;
    }
    EXPECT_EQ(ma[e]["train_scenes"], mb[e]["train_scenes"]);
    EXPECT_EQ(ma[e]["val_scenes"], mb[e]["val_scenes"]);
  }
}

TEST_F(DataParallel, TwoRanksTrainWhatOneProcessAccumulatingTheSameStepsTrains) {
  auto two = run("launch --nproc 2 --" + join(train_args("two", 2)));
  ASSERT_EQ(two.exit_code, 0) << two.err;
  EXPECT_NE(two.out.find("trained 2 epochs"), std::string::npos) << two.out;
  // Rank 0 alone prints and writes.
  EXPECT_EQ(jp::testing::count_lines(two.out), 1) << two.out;
  auto one = run(join(train_args("one", 2, {"--set", "run.accumulate=2"})));
  ASSERT_EQ(one.exit_code, 0) << one.err;

  const double shared = max_difference(load(path("two") + "/last.ckpt"), load(path("one") + "/last.ckpt"));
  EXPECT_LT(shared, 1e-5);  // bit-identical here: the same sums in the same order
  expect_same_metrics(path("two"), path("one"));
  EXPECT_EQ(metrics(path("two"))[0]["train_scenes"].get<int>(), 12);

  // Different from one process that takes one slot per step: the two ranks really did share
  // the steps rather than each training on its own.
  auto plain = run(join(train_args("plain", 2)));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const double other = max_difference(load(path("two") + "/last.ckpt"), load(path("plain") + "/last.ckpt"));
  EXPECT_GT(other, 1e-4);
}

// The CVAE too (posterior noise, KL, its own validation on prior samples).
TEST_F(DataParallel, TwoRanksTrainTheCvaeLikeOneProcessAccumulating) {
  const std::vector<std::string> cvae = {"--set", "model.cvae_sft_layers=1", "--set",
                                         "model.latent_dim=4"};
  auto two = run("launch --nproc 2 --" + join(train_args("cvae_two", 2, cvae, "paper/cvae_small_beta.yaml")));
  ASSERT_EQ(two.exit_code, 0) << two.err;
  auto with_accumulation = cvae;
  with_accumulation.insert(with_accumulation.end(), {"--set", "run.accumulate=2"});
  auto one = run(join(train_args("cvae_one", 2, with_accumulation, "paper/cvae_small_beta.yaml")));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  EXPECT_LT(max_difference(load(path("cvae_two") + "/last.ckpt"), load(path("cvae_one") + "/last.ckpt")),
            1e-5);
  expect_same_metrics(path("cvae_two"), path("cvae_one"));
}

TEST_F(DataParallel, ResumeContinuesADataParallelRunExactly) {
  auto whole = run("launch --nproc 2 --" + join(train_args("whole", 2)));
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  auto first = run("launch --nproc 2 --" + join(train_args("parts", 1)));
  ASSERT_EQ(first.exit_code, 0) << first.err;
  auto rest = run("launch --nproc 2 -- train --resume --data " + path("cache") + " --out " +
                  path("parts") + " --set run.epochs=2");
  ASSERT_EQ(rest.exit_code, 0) << rest.err;
  EXPECT_LT(max_difference(load(path("whole") + "/last.ckpt"), load(path("parts") + "/last.ckpt")),
            1e-6);
  expect_same_metrics(path("whole"), path("parts"));
}

std::vector<std::string> rank_env(int rank, int port) {
  return {"RANK=" + std::to_string(rank), "LOCAL_RANK=" + std::to_string(rank), "WORLD_SIZE=2",
          "LOCAL_WORLD_SIZE=2", "MASTER_ADDR=127.0.0.1", "MASTER_PORT=" + std::to_string(port)};
}

int test_port() { return jp::testing::free_loopback_port(); }

TEST_F(DataParallel, ARankThatDiesStopsTheOthersWithAClearMessage) {
  const int port = test_port();
  auto args = train_args("dead", 500, {"--dist-timeout", "60"});
  const std::string dir = jp::testing::make_temp_dir("jp-dist-dead").string();
  auto rank0 = jp::testing::spawn_binary(JP_BINARY, args, rank_env(0, port), dir + "/0.out", dir + "/0.err");
  auto rank1 = jp::testing::spawn_binary(JP_BINARY, args, rank_env(1, port), dir + "/1.out", dir + "/1.err");
  ASSERT_GT(rank0.pid, 0);
  ASSERT_GT(rank1.pid, 0);
  // Wait until the run has finished an epoch (both ranks are in the training loop), then kill
  // rank 1 the hard way.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(path("dead") + "/metrics.jsonl") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(fs::exists(path("dead") + "/metrics.jsonl")) << jp::testing::read_text_file(dir + "/0.err");
  ::kill(rank1.pid, SIGKILL);
  EXPECT_EQ(jp::testing::wait_for(rank1, 30), 128 + SIGKILL);
  // Rank 0 stops on its own (it was given a 60 s collective timeout, but a closed connection is
  // seen at once), with one line naming itself and the failed collective.
  const int code = jp::testing::wait_for(rank0, 60);
  EXPECT_EQ(code, 1);
  const std::string err = jp::testing::read_text_file(dir + "/0.err");
  const std::string last = err.substr(err.rfind("jointpred:") == std::string::npos ? 0 : err.rfind("jointpred:"));
  EXPECT_NE(last.find("rank 0:"), std::string::npos) << err;
  EXPECT_NE(last.find("failed"), std::string::npos) << err;
  EXPECT_NE(last.find("another rank exited"), std::string::npos) << err;
  EXPECT_EQ(jp::testing::count_lines(last), 1) << err;
}

TEST_F(DataParallel, LaunchStopsEveryRankWhenOneIsKilled) {
  const std::string dir = jp::testing::make_temp_dir("jp-dist-launch").string();
  std::vector<std::string> args = {"launch", "--nproc", "2", "--grace", "5", "--"};
  const auto train = train_args("launched", 500);
  args.insert(args.end(), train.begin(), train.end());
  auto launcher = jp::testing::spawn_binary(JP_BINARY, args, {}, dir + "/l.out", dir + "/l.err");
  ASSERT_GT(launcher.pid, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(path("launched") + "/metrics.jsonl") &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const std::string log = jp::testing::read_text_file(dir + "/l.err");
  const auto at = log.find("rank 1 of 2 is pid ");
  ASSERT_NE(at, std::string::npos) << log;
  const int pid = std::stoi(log.substr(at + std::string("rank 1 of 2 is pid ").size()));
  ::kill(pid, SIGKILL);
  EXPECT_EQ(jp::testing::wait_for(launcher, 60), 1);
  const std::string err = jp::testing::read_text_file(dir + "/l.err");
  EXPECT_NE(err.find("jointpred: launch: rank 1 (pid " + std::to_string(pid) +
                     ") was killed by signal 9"),
            std::string::npos)
      << err;
  // Rank 0 is gone too (no orphan left training).
  EXPECT_NE(::kill(std::stoi(log.substr(log.find("rank 0 of 2 is pid ") + 19)), 0), 0);
}

TEST_F(DataParallel, RanksWithDifferentConfigurationsAreRefused) {
  const int port = test_port();
  const std::string dir = jp::testing::make_temp_dir("jp-dist-config").string();
  auto rank0 = jp::testing::spawn_binary(JP_BINARY, train_args("mixed", 2), rank_env(0, port),
                                         dir + "/0.out", dir + "/0.err");
  auto rank1 = jp::testing::spawn_binary(JP_BINARY, train_args("mixed", 3), rank_env(1, port),
                                         dir + "/1.out", dir + "/1.err");
  EXPECT_EQ(jp::testing::wait_for(rank0, 60), 1);
  EXPECT_EQ(jp::testing::wait_for(rank1, 60), 1);
  for (const char* name : {"/0.err", "/1.err"}) {
    const std::string err = jp::testing::read_text_file(dir + name);
    EXPECT_NE(err.find("differ in configuration or data"), std::string::npos) << err;
    EXPECT_EQ(jp::testing::count_lines(err), 1) << err;
  }
}

TEST_F(DataParallel, BadEnvironmentAndFlagsGetOneLineErrors) {
  struct Case {
    std::vector<std::string> env;
    std::vector<std::string> extra;
    const char* expected;
  };
  const std::vector<Case> cases = {
      {{"WORLD_SIZE=2", "RANK=2", "MASTER_ADDR=127.0.0.1"}, {}, "RANK='2'"},
      {{"WORLD_SIZE=two", "RANK=0"}, {}, "WORLD_SIZE='two'"},
      {{"WORLD_SIZE=2", "RANK=0", "MASTER_ADDR=127.0.0.1", "MASTER_PORT=99999"}, {}, "MASTER_PORT"},
      {{"WORLD_SIZE=2", "RANK=1"}, {}, "MASTER_ADDR is not set"},
      {{"WORLD_SIZE=1", "RANK=0", "MASTER_ADDR=127.0.0.1", "MASTER_PORT=" + std::to_string(test_port())},
       {"--dist-backend", "nccl"}, "nccl"},
  };
  const std::string dir = jp::testing::make_temp_dir("jp-dist-bad").string();
  for (const auto& c : cases) {
    auto args = train_args("bad", 1, c.extra);
    auto child = jp::testing::spawn_binary(JP_BINARY, args, c.env, dir + "/out", dir + "/err");
    EXPECT_EQ(jp::testing::wait_for(child, 60), 1) << c.expected;
    const std::string err = jp::testing::read_text_file(dir + "/err");
    EXPECT_NE(err.find(c.expected), std::string::npos) << err;
    EXPECT_EQ(jp::testing::count_lines(err), 1) << err;
  }
  auto no_command = run("launch --nproc 2 --");
  EXPECT_NE(no_command.exit_code, 0);
  EXPECT_EQ(jp::testing::count_lines(no_command.err), 1) << no_command.err;
  auto loopback = run("launch --nproc 2 --nnodes 2 --master-port 1234 -- train");
  EXPECT_EQ(loopback.exit_code, 1);
  EXPECT_NE(loopback.err.find("--master-addr"), std::string::npos) << loopback.err;
  auto bad_node = run("launch --nproc 2 --nnodes 2 --node-rank 2 --master-port 1234 -- train");
  EXPECT_EQ(bad_node.exit_code, 1);
  EXPECT_NE(bad_node.err.find("--node-rank"), std::string::npos) << bad_node.err;
}

}  // namespace

// The c10d communicator on loopback: two ranks (threads of this process, each with its own
// TCPStore client and Gloo group) sum, broadcast, compare and agree; buckets split by size and
// dtype and copy back into non-contiguous tensors; the torchrun environment is parsed strictly.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <unistd.h>

#include <cstdlib>
#include <functional>
#include <thread>

#include "jp/train/communicator.h"
#include "support/run_binary.h"

namespace jp::train {
namespace {

int test_port() { return jp::testing::free_loopback_port(); }

// Runs `body(comm)` on two ranks at once; the communicators use small buckets.
void on_two_ranks(int port, const std::function<void(Communicator&)>& body) {
  auto rank_main = [&](int rank) {
    DistEnv env;
    env.rank = rank;
    env.world_size = 2;
    env.local_rank = rank;
    env.local_world_size = 2;
    env.master_port = port;
    Communicator::Options options;
    options.timeout = std::chrono::seconds(30);
    options.bucket_bytes = 64;  // 16 floats: several buckets
    auto comm = Communicator::connect(env, options, torch::Device(torch::kCPU));
    ASSERT_TRUE(comm) << comm.error();
    body(**comm);
  };
  std::thread other(rank_main, 1);
  rank_main(0);
  other.join();
}

TEST(Communicator, PlansBucketsBySizeAndDtype) {
  const std::vector<torch::Tensor> tensors = {
      torch::zeros({4}), torch::zeros({4}), torch::zeros({20}), torch::zeros({2}),
      torch::zeros({2}, torch::kFloat64), torch::zeros({1})};
  const auto buckets = plan_buckets(tensors, 64);
  // 16 + 16 bytes; 80 bytes alone (larger than a bucket); 8 bytes; another dtype; back to f32.
  const std::vector<std::pair<size_t, size_t>> expected = {{0, 2}, {2, 3}, {3, 4}, {4, 5}, {5, 6}};
  EXPECT_EQ(buckets, expected);
  EXPECT_EQ(plan_buckets(tensors, 1 << 20).size(), 3u);  // dtype changes still split
  EXPECT_TRUE(plan_buckets({}, 64).empty());
}

TEST(Communicator, SumsBroadcastsComparesAndAgreesAcrossTwoRanks) {
  on_two_ranks(test_port(), [](Communicator& comm) {
    const double r = comm.rank();
    // Mixed sizes and dtypes, and a non-contiguous view that must be written back.
    auto big = torch::arange(30, torch::kFloat32) + r;
    auto base = torch::full({4, 3}, 1.0 + r);
    auto column = base.select(1, 1);  // non-contiguous
    auto wide = torch::full({3}, 10.0 * (r + 1), torch::kFloat64);
    ASSERT_TRUE(comm.all_reduce_sum({big, column, wide}, "test sum"));
    EXPECT_TRUE(big.equal(torch::arange(30, torch::kFloat32) * 2 + 1));
    EXPECT_TRUE(column.equal(torch::full({4}, 3.0)));
    EXPECT_EQ(base.select(1, 0)[0].item<float>(), static_cast<float>(1.0 + r));  // untouched
    EXPECT_TRUE(wide.equal(torch::full({3}, 30.0, torch::kFloat64)));

    auto values = comm.all_reduce_sum(std::vector<double>{r, 1.5}, "test values");
    ASSERT_TRUE(values);
    EXPECT_EQ(*values, (std::vector<double>{1.0, 3.0}));

    auto mine = torch::full({40}, r);
    ASSERT_TRUE(comm.broadcast({mine}, "test broadcast", /*root=*/1));
    EXPECT_TRUE(mine.equal(torch::full({40}, 1.0)));

    auto same = comm.all_equal(0xFFFFFFFFFFFFFFFFull, "same");
    ASSERT_TRUE(same);
    EXPECT_TRUE(*same);
    auto differ = comm.all_equal(comm.rank() == 0 ? 0ull : 0xFFFFFFFFFFFFFFFFull, "differ");
    ASSERT_TRUE(differ);
    EXPECT_FALSE(*differ);

    EXPECT_TRUE(comm.agree({}, "both fine"));
    const Status mine_status = comm.rank() == 1 ? Status(Error("disk full")) : Status();
    const Status agreed = comm.agree(mine_status, "saving");
    ASSERT_FALSE(agreed);
    if (comm.rank() == 1) {
      EXPECT_EQ(agreed.message(), "disk full");
    } else {
      EXPECT_NE(agreed.message().find("saving failed on rank 1"), std::string::npos)
          << agreed.message();
    }
  });
}

TEST(Communicator, RefusesUnknownBackends) {
  DistEnv env;
  Communicator::Options options;
  options.backend = "mpi";
  auto comm = Communicator::connect(env, options, torch::Device(torch::kCPU));
  ASSERT_FALSE(comm);
  EXPECT_NE(comm.error().find("'mpi'"), std::string::npos) << comm.error();
}

class ScopedEnv {
 public:
  explicit ScopedEnv(std::vector<std::pair<std::string, std::string>> values) {
    for (const char* name : {"RANK", "WORLD_SIZE", "LOCAL_RANK", "LOCAL_WORLD_SIZE",
                             "MASTER_ADDR", "MASTER_PORT"}) {
      ::unsetenv(name);
    }
    for (const auto& [name, value] : values) ::setenv(name.c_str(), value.c_str(), 1);
  }
  ~ScopedEnv() {
    for (const char* name : {"RANK", "WORLD_SIZE", "LOCAL_RANK", "LOCAL_WORLD_SIZE",
                             "MASTER_ADDR", "MASTER_PORT"}) {
      ::unsetenv(name);
    }
  }
};

TEST(DistEnv, ParsesTorchrunVariablesStrictly) {
  {
    ScopedEnv env({});
    auto parsed = dist_env_from_environment();
    ASSERT_TRUE(parsed);
    EXPECT_FALSE(parsed->has_value());  // a plain process
  }
  {
    ScopedEnv env({{"WORLD_SIZE", "4"}, {"RANK", "3"}, {"LOCAL_RANK", "1"},
                   {"LOCAL_WORLD_SIZE", "2"}, {"MASTER_ADDR", "10.0.0.1"}, {"MASTER_PORT", "1234"}});
    auto parsed = dist_env_from_environment();
    ASSERT_TRUE(parsed) << parsed.error();
    ASSERT_TRUE(parsed->has_value());
    EXPECT_EQ((*parsed)->rank, 3);
    EXPECT_EQ((*parsed)->world_size, 4);
    EXPECT_EQ((*parsed)->local_rank, 1);
    EXPECT_EQ((*parsed)->local_world_size, 2);
    EXPECT_EQ((*parsed)->master_addr, "10.0.0.1");
    EXPECT_EQ((*parsed)->master_port, 1234);
  }
  const std::vector<std::pair<std::vector<std::pair<std::string, std::string>>, std::string>> bad = {
      {{{"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}}, "RANK is not"},
      {{{"WORLD_SIZE", "2"}, {"RANK", "2"}, {"MASTER_ADDR", "h"}}, "RANK='2'"},
      {{{"WORLD_SIZE", "0"}, {"RANK", "0"}}, "WORLD_SIZE='0'"},
      {{{"WORLD_SIZE", "2"}, {"RANK", "1x"}, {"MASTER_ADDR", "h"}}, "RANK='1x'"},
      {{{"WORLD_SIZE", "2"}, {"RANK", "1"}}, "MASTER_ADDR"},
      {{{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"MASTER_ADDR", "h"}, {"MASTER_PORT", "0"}}, "MASTER_PORT"},
      {{{"WORLD_SIZE", "4"}, {"RANK", "1"}, {"MASTER_ADDR", "h"}, {"LOCAL_RANK", "2"},
        {"LOCAL_WORLD_SIZE", "2"}}, "LOCAL_RANK=2"},
  };
  for (const auto& [values, expected] : bad) {
    ScopedEnv env(values);
    auto parsed = dist_env_from_environment();
    ASSERT_FALSE(parsed) << expected;
    EXPECT_NE(parsed.error().find(expected), std::string::npos) << parsed.error();
  }
}

}  // namespace
}  // namespace jp::train

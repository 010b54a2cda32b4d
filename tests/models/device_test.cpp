// The one parser of device names: the spelling check (configurations, checked anywhere) and the
// availability check (where a run starts) give one-line errors naming the device.
#include <gtest/gtest.h>
#include <torch/cuda.h>

#include <string>

#include "jp/models/device.h"

namespace jp::models {
namespace {

TEST(Device, NamesAreParsedWithoutAskingForTheDevice) {
  EXPECT_TRUE(parse_device_name("cpu").value().is_cpu());
  const auto cuda = parse_device_name("cuda");
  ASSERT_TRUE(cuda) << cuda.error();
  EXPECT_TRUE(cuda->is_cuda());
  EXPECT_FALSE(cuda->has_index());
  const auto second = parse_device_name("cuda:1");
  ASSERT_TRUE(second) << second.error();
  EXPECT_EQ(second->index(), 1);
  for (const std::string bad : {"", "CPU", "cudax", "cuda:", "cuda:-1", "cuda:1x", "cuda:300",
                                "cuda:99999999999", "tpu", " cpu"}) {
    const auto parsed = parse_device_name(bad);
    ASSERT_FALSE(parsed) << bad;
    EXPECT_EQ(parsed.error(), "device '" + bad + "': not a device (cpu, cuda or cuda:N)");
  }
}

TEST(Device, AnUnusableDeviceIsAnErrorBeforeAnyWork) {
  EXPECT_TRUE(parse_device("cpu").value().is_cpu());
  EXPECT_FALSE(parse_device("cudax"));
  if (torch::cuda::is_available()) {
    EXPECT_TRUE(parse_device("cuda"));
    const auto past = parse_device("cuda:" + std::to_string(torch::cuda::device_count()));
    ASSERT_FALSE(past);
    EXPECT_NE(past.error().find("GPUs (cuda:0.."), std::string::npos) << past.error();
  } else {
    const auto cuda = parse_device("cuda:0");
    ASSERT_FALSE(cuda);
    EXPECT_NE(cuda.error().find("device 'cuda:0': CUDA is not available"), std::string::npos)
        << cuda.error();
  }
}

}  // namespace
}  // namespace jp::models

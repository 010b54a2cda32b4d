// `--device cpu|cuda|cuda:N` for the model benchmarks (bench_models, bench_train,
// bench_joint_models): taken out of argv before Google Benchmark reads its flags, parsed by the
// one device parser (models/device.h; an unusable device is one line and exit code 1). On a GPU
// every timed region is closed by models::synchronize, so that a time covers the work queued.
#pragma once

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "jp/models/device.h"

namespace jp::bench {

inline torch::Device& device() {
  static torch::Device instance(torch::kCPU);
  return instance;
}

// Waits for the device's queued work (nothing on the CPU).
inline void sync() { models::synchronize(device()); }

// Removes `--device X` / `--device=X` from argv and sets device(); exits on an unusable device.
inline void take_device_flag(int* argc, char** argv) {
  int out = 1;
  for (int i = 1; i < *argc; ++i) {
    std::string value;
    if (std::strncmp(argv[i], "--device=", 9) == 0) {
      value = argv[i] + 9;
    } else if (std::strcmp(argv[i], "--device") == 0 && i + 1 < *argc) {
      value = argv[++i];
    } else {
      argv[out++] = argv[i];
      continue;
    }
    auto parsed = models::parse_device(value);
    if (!parsed) {
      std::fprintf(stderr, "%s: --device: %s\n", argv[0], parsed.error().c_str());
      std::exit(1);
    }
    device() = *parsed;
  }
  *argc = out;
  argv[out] = nullptr;
}

// The main() of a model benchmark: --device, then Google Benchmark's own flags and run.
inline int run_benchmarks(int argc, char** argv) {
  take_device_flag(&argc, argv);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace jp::bench

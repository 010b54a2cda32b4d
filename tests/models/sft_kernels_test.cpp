// The fused SFT's kernels against ATen: the attention kernel (scores, softmax, weighted sums)
// against bmm + softmax + bmm, sender counts rising and falling between calls so that the
// per-thread weight buffer grows; the packed GEMM and the fused memory + edge-update tile against
// linear / layer_norm / relu, for every instruction set this CPU supports.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstring>
#include <string>
#include <vector>

#include "jp/models/layers/sft_kernels.h"
#include "model_test_util.h"

namespace jp::models {
namespace {

using testing::max_abs_diff;
constexpr int64_t kHeads = kernels::kAttentionHeads;

torch::Tensor reference_attention(const torch::Tensor& p, const torch::Tensor& qk) {
  // p [R, S, D], qk [R, H, D] -> [R, H, D]
  return at::bmm(at::bmm(qk, p.transpose(1, 2)).softmax(-1), p);
}

torch::Tensor kernel_attention(const torch::Tensor& p, const torch::Tensor& qk) {
  auto agg = torch::full({p.size(0), kHeads, p.size(2)}, 123.f);
  kernels::attention_rows(p.data_ptr<float>(), qk.data_ptr<float>(), agg.data_ptr<float>(),
                          p.size(0), p.size(1), p.size(2));
  return agg;
}

TEST(SftKernelsTest, AttentionRowsMatchSoftmaxAttention) {
  torch::manual_seed(0);
  for (int64_t dim : {16, 64, 128}) {
    for (int64_t senders : {1, 2, 7, 80, 333}) {
      SCOPED_TRACE(std::to_string(dim) + "/" + std::to_string(senders));
      auto p = torch::randn({3, senders, dim}).relu();  // memory rows are ReLU outputs
      auto qk = torch::randn({3, kHeads, dim}) * 0.5;
      auto expected = reference_attention(p, qk);
      EXPECT_LT(max_abs_diff(kernel_attention(p, qk), expected), 1e-5);
    }
  }
}

TEST(SftKernelsTest, AttentionRowsStableForRisingAndExtremeScores) {
  torch::manual_seed(1);
  const int64_t senders = 50, dim = 128;
  // Scores that rise with the sender (the maximum is the last sender) and spread up to the
  // hundreds (exp underflows for most senders).
  auto dir = torch::randn({dim}).abs();
  auto ramp = torch::linspace(0.1, 5.0, senders).view({1, senders, 1});
  auto noise = torch::rand({1, senders, dim}) * 0.1;
  auto p = ramp * dir.view({1, 1, dim}) + noise;
  auto qk = (dir / dir.norm()).view({1, 1, dim}).expand({1, kHeads, dim}).contiguous() *
            torch::linspace(0.5, 60, kHeads).view({1, kHeads, 1});
  auto expected = reference_attention(p, qk);
  auto ours = kernel_attention(p, qk);
  EXPECT_TRUE(torch::isfinite(ours).all().item<bool>());
  EXPECT_LT(max_abs_diff(ours, expected), 1e-4 * expected.abs().max().item<double>());
  // Reversed order: the first sender holds the maximum.
  auto p_rev = p.flip(1).contiguous();
  EXPECT_LT(max_abs_diff(kernel_attention(p_rev, qk), expected),
            1e-4 * expected.abs().max().item<double>());
}

using kernels::KernelIsa;

std::vector<KernelIsa> supported_isas() {
  std::vector<KernelIsa> out;
  for (KernelIsa isa : {KernelIsa::kGeneric, KernelIsa::kAvx2, KernelIsa::kAvx512}) {
    if (kernels::isa_supported(isa)) out.push_back(isa);
  }
  return out;
}

TEST(SftKernelsTest, GenericIsaAlwaysSupportedAndBestIsSupported) {
  EXPECT_TRUE(kernels::isa_supported(KernelIsa::kGeneric));
  EXPECT_TRUE(kernels::isa_supported(kernels::best_isa()));
}

TEST(SftKernelsTest, PackedGemmMatchesMatmulForEveryIsaAndShape) {
  torch::manual_seed(2);
  struct Shape {
    int64_t k, n;
  };
  // D = 128 (the SFT), ActorNet's convolution shapes (3 C x O), a remainder panel of 16 columns
  // after panels of 32 (48, 80), odd K, and the largest supported sizes.
  const std::vector<Shape> shapes = {{128, 128}, {42, 32},  {384, 128}, {16, 16},
                                     {100, 48},  {7, 80},   {768, 256}, {1024, 1024}};
  for (KernelIsa isa : supported_isas()) {
    for (const auto& [k, n] : shapes) {
      for (int64_t m : {0, 1, 5, 6, 12, 13, 37, 389}) {
        SCOPED_TRACE(std::string(kernels::isa_name(isa)) + " M " + std::to_string(m) + " K " +
                     std::to_string(k) + " N " + std::to_string(n));
        // W is a column slice of a wider weight, so that ldw > K is exercised.
        auto wide = torch::randn({n, k + 5});
        auto w = wide.narrow(1, 3, k);
        auto a = torch::randn({m, k});
        auto packed = kernels::pack_linear_weight(wide.data_ptr<float>() + 3, n, k, k + 5, isa);
        EXPECT_EQ(packed.isa, isa);
        if (m == 0) {
          // The same panels from B = W^T given row-major, rows N + 16 apart (pack_matrix).
          auto b_wide = torch::zeros({k, n + 16});
          b_wide.narrow(1, 0, n).copy_(w.t());
          const auto from_rows = kernels::pack_matrix(b_wide.data_ptr<float>(), k, n, n + 16, isa);
          EXPECT_EQ(from_rows.isa, isa);
          EXPECT_EQ(from_rows.k, k);
          EXPECT_EQ(from_rows.n, n);
          EXPECT_TRUE(from_rows.data == packed.data);
        }
        auto bias = torch::randn({n});
        auto c = torch::full({m, n}, 7.f);
        auto cb = torch::full({m, n}, 7.f);
        kernels::gemm(a.data_ptr<float>(), m, packed, c.data_ptr<float>());
        kernels::gemm(a.data_ptr<float>(), m, packed, cb.data_ptr<float>(), bias.data_ptr<float>());
        if (m == 0) continue;
        auto expected = at::linear(a.to(torch::kDouble), w.to(torch::kDouble));
        EXPECT_LT(max_abs_diff(c.to(torch::kDouble), expected), 2e-5 * std::sqrt(double(k)));
        EXPECT_LT(max_abs_diff(cb.to(torch::kDouble), expected + bias.to(torch::kDouble)),
                  2e-5 * std::sqrt(double(k)));
      }
    }
  }
}

// The bfloat16 GEMM computes the products of A and B rounded to bfloat16 (round to nearest even,
// as torch's .to(kBFloat16)), summed in fp32: against the double-precision product of the rounded
// inputs it is as close as an fp32 sum; against the unrounded fp32 product it is bfloat16-close.
TEST(SftKernelsTest, Bf16GemmIsTheProductOfTheRoundedInputs) {
  if (!kernels::isa_supported(KernelIsa::kAvx512Bf16)) {
    GTEST_SKIP() << "this CPU has no AVX512-BF16";
  }
  EXPECT_NE(kernels::best_isa(), KernelIsa::kAvx512Bf16);  // asked for, never the default
  torch::manual_seed(12);
  struct Shape {
    int64_t k, n;
  };
  const std::vector<Shape> shapes = {{128, 128}, {42, 32}, {384, 128}, {16, 16},
                                     {100, 48},  {7, 80},  {33, 64},   {1024, 1024}};
  for (const auto& [k, n] : shapes) {
    for (int64_t m : {1, 5, 12, 13, 37, 389}) {
      SCOPED_TRACE("M " + std::to_string(m) + " K " + std::to_string(k) + " N " +
                   std::to_string(n));
      auto wide = torch::randn({n, k + 5});
      auto w = wide.narrow(1, 3, k);
      auto a = torch::randn({m, k});
      const auto packed = kernels::pack_linear_weight(wide.data_ptr<float>() + 3, n, k, k + 5,
                                                      KernelIsa::kAvx512Bf16);
      EXPECT_EQ(packed.isa, KernelIsa::kAvx512Bf16);
      EXPECT_EQ(static_cast<int64_t>(packed.data.size()), (k + 1) / 2 * n);
      auto b_rows = w.t().contiguous();
      const auto from_rows =
          kernels::pack_matrix(b_rows.data_ptr<float>(), k, n, n, KernelIsa::kAvx512Bf16);
      EXPECT_TRUE(std::memcmp(from_rows.data.data(), packed.data.data(),
                              packed.data.size() * sizeof(float)) == 0);
      auto bias = torch::randn({n});
      auto c = torch::full({m, n}, 7.f);
      kernels::gemm(a.data_ptr<float>(), m, packed, c.data_ptr<float>(), bias.data_ptr<float>());
      const auto rounded = [](const torch::Tensor& t) {
        return t.to(torch::kBFloat16).to(torch::kDouble);
      };
      const auto exact = at::linear(rounded(a), rounded(w)) + bias.to(torch::kDouble);
      const auto magnitude = at::linear(rounded(a).abs(), rounded(w).abs());
      // fp32 accumulation: within a few float ulps of the sum of magnitudes.
      EXPECT_LT(((c.to(torch::kDouble) - exact).abs() / (magnitude + 1)).max().item<double>(),
                2e-6 * std::sqrt(double(k)));
      // Against the fp32 inputs: bfloat16's 2^-9 relative rounding of each factor.
      const auto fp32 =
          at::linear(a.to(torch::kDouble), w.to(torch::kDouble)) + bias.to(torch::kDouble);
      EXPECT_LT(((c.to(torch::kDouble) - fp32).abs() / (magnitude + 1)).max().item<double>(),
                2 * std::ldexp(1.0, -8));
    }
  }
  // Inference only: the training GEMM refuses it.
  std::vector<float> x(16 * 16, 1.f), y(16 * 16, 0.f);
  EXPECT_THROW(kernels::gemm_tn_acc(x.data(), 16, x.data(), 16, y.data(), 16, 16, 16,
                                    KernelIsa::kAvx512Bf16),
               std::exception);
}

TEST(SftKernelsTest, TransposedGemmAccumulatesATransposeBForEveryIsaAndShape) {
  torch::manual_seed(4);
  // M: D = 128 and remainders of every block size (8 / 6 / 4 rows, then 4, 2, 1); N: panels of 32
  // and a remainder vector of 16; K: none, one, and more pair rows than a tile.
  for (KernelIsa isa : supported_isas()) {
    for (int64_t m : {1, 3, 7, 13, 37, 128}) {
      for (int64_t n : {16, 48, 128}) {
        for (int64_t k : {0, 1, 5, 513}) {
          SCOPED_TRACE(std::string(kernels::isa_name(isa)) + " M " + std::to_string(m) + " N " +
                       std::to_string(n) + " K " + std::to_string(k));
          // A and B as column slices of wider rows (lda > M, ldb > N).
          auto a_wide = torch::randn({k, m + 3});
          auto b_wide = torch::randn({k, n + 16});
          auto a = a_wide.narrow(1, 0, m);
          auto b = b_wide.narrow(1, 16, n);
          auto c0 = torch::randn({m, n});
          auto c = c0.clone();
          kernels::gemm_tn_acc(a_wide.data_ptr<float>(), m + 3, b_wide.data_ptr<float>() + 16,
                               n + 16, c.data_ptr<float>(), m, n, k, isa);
          auto expected = c0.to(torch::kDouble) + at::mm(a.t().to(torch::kDouble),
                                                         b.to(torch::kDouble));
          EXPECT_LT(max_abs_diff(c.to(torch::kDouble), expected),
                    2e-5 * std::sqrt(double(k + 1)));
        }
      }
    }
  }
}

TEST(SftKernelsTest, PackingRejectsUnsupportedShapesClearly) {
  auto w = torch::randn({24, 8});
  try {
    (void)kernels::pack_linear_weight(w.data_ptr<float>(), 24, 8, 8);
    FAIL() << "N = 24 was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("N % 16 == 0"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)kernels::pack_linear_weight(w.data_ptr<float>(), 16, 8, 4), std::exception);
  EXPECT_THROW((void)kernels::pack_matrix(w.data_ptr<float>(), 8, 24, 24), std::exception);
  EXPECT_THROW((void)kernels::pack_matrix(w.data_ptr<float>(), 8, 16, 8), std::exception);
}

// The pair memory and edge update of one tile, composed from ATen ops in double.
struct TileReference {
  torch::Tensor mem, edge;
};
TileReference reference_tile(const torch::Tensor& edge, const torch::Tensor& w_e,
                             const torch::Tensor& recv, const torch::Tensor& send,
                             const torch::Tensor& mg, const torch::Tensor& mb,
                             const torch::Tensor& w_pe, const torch::Tensor& bias,
                             const torch::Tensor& gg, const torch::Tensor& gb,
                             const torch::Tensor& eg, const torch::Tensor& eb, int64_t rows,
                             int64_t senders, int64_t edge_pairs) {
  auto d = [](const torch::Tensor& t) { return t.to(torch::kDouble); };
  const int64_t dm = w_e.size(0), de = w_e.size(1);
  auto pre = at::linear(d(edge), d(w_e)).view({rows, senders, dm}) + d(recv).unsqueeze(1) +
             d(send).unsqueeze(0);
  auto mem = at::layer_norm(pre, {dm}, d(mg), d(mb), 1e-5).relu().view({rows * senders, dm});
  auto out = d(edge).clone();
  if (edge_pairs > 0) {
    auto e = out.narrow(0, 0, edge_pairs);
    auto g = at::layer_norm(at::linear(mem.narrow(0, 0, edge_pairs), d(w_pe), d(bias)), {de},
                            d(gg), d(gb), 1e-5)
                 .relu();
    e.copy_(at::layer_norm(e + g, {de}, d(eg), d(eb), 1e-5));
  }
  return {mem, out};
}

TEST(SftKernelsTest, MemoryEdgeTileMatchesLayerOpsForEveryIsa) {
  torch::manual_seed(3);
  struct Case {
    int64_t dm, de, rows, senders, edge_receivers;
  };
  // D = D_e = 128 (the fixed-size instantiation), D != D_e, pair counts that are not multiples of
  // any register tile, all, some and none of the receivers with an edge update.
  const std::vector<Case> cases = {{128, 128, 3, 80, 3}, {128, 128, 4, 13, 2},
                                   {128, 128, 1, 1, 1},  {64, 32, 5, 7, 0},
                                   {48, 80, 2, 11, 1},   {128, 128, 2, 37, 0}};
  for (KernelIsa isa : supported_isas()) {
    for (const auto& c : cases) {
      SCOPED_TRACE(std::string(kernels::isa_name(isa)) + " D " + std::to_string(c.dm) + " D_e " +
                   std::to_string(c.de) + " rows " + std::to_string(c.rows) + " senders " +
                   std::to_string(c.senders) + " edge receivers " +
                   std::to_string(c.edge_receivers));
      const int64_t pairs = c.rows * c.senders;
      auto edge = torch::randn({pairs, c.de});
      auto w_e = torch::randn({c.dm, c.de}) / std::sqrt(double(c.de));
      auto recv = torch::randn({c.rows, c.dm});
      auto send = torch::randn({c.senders, c.dm});
      auto mg = torch::rand({c.dm}) + 0.5, mb = torch::randn({c.dm}) * 0.1;
      auto w_pe = torch::randn({c.de, c.dm}) / std::sqrt(double(c.dm));
      auto bias = torch::randn({c.de}) * 0.1;
      auto gg = torch::rand({c.de}) + 0.5, gb = torch::randn({c.de}) * 0.1;
      auto eg = torch::rand({c.de}) + 0.5, eb = torch::randn({c.de}) * 0.1;
      const int64_t edge_pairs = c.edge_receivers * c.senders;
      auto ref = reference_tile(edge, w_e, recv, send, mg, mb, w_pe, bias, gg, gb, eg, eb, c.rows,
                                c.senders, edge_pairs);

      const auto pm = kernels::pack_linear_weight(w_e.data_ptr<float>(), c.dm, c.de, c.de, isa);
      const auto pe = kernels::pack_linear_weight(w_pe.data_ptr<float>(), c.de, c.dm, c.dm, isa);
      auto e_out = edge.clone();
      auto mem = torch::full({pairs, c.dm}, 5.f);
      kernels::MemoryEdgeTile t;
      t.edge = e_out.data_ptr<float>();
      t.mem = mem.data_ptr<float>();
      t.recv = recv.data_ptr<float>();
      t.send = send.data_ptr<float>();
      t.mem_gamma = mg.data_ptr<float>();
      t.mem_beta = mb.data_ptr<float>();
      t.w_mem = &pm;
      t.rows = c.rows;
      t.senders = c.senders;
      t.edge_pairs = edge_pairs;
      t.w_edge = &pe;
      t.edge_bias = bias.data_ptr<float>();
      t.g_gamma = gg.data_ptr<float>();
      t.g_beta = gb.data_ptr<float>();
      t.e_gamma = eg.data_ptr<float>();
      t.e_beta = eb.data_ptr<float>();
      kernels::memory_edge_rows(t);
      EXPECT_LT(max_abs_diff(mem.to(torch::kDouble), ref.mem), 2e-5);
      EXPECT_LT(max_abs_diff(e_out.to(torch::kDouble), ref.edge), 2e-5);
      // Rows past edge_pairs are left exactly as they were.
      if (edge_pairs < pairs) {
        EXPECT_TRUE(torch::equal(e_out.narrow(0, edge_pairs, pairs - edge_pairs),
                                 edge.narrow(0, edge_pairs, pairs - edge_pairs)));
      }
    }
  }
}

TEST(SftKernelsTest, MemoryEdgeTileRejectsMismatchedPackings) {
  if (!kernels::isa_supported(KernelIsa::kAvx2)) GTEST_SKIP() << "needs two instruction sets";
  auto w = torch::randn({32, 32});
  const auto pm = kernels::pack_linear_weight(w.data_ptr<float>(), 32, 32, 32, KernelIsa::kAvx2);
  const auto pe =
      kernels::pack_linear_weight(w.data_ptr<float>(), 32, 32, 32, KernelIsa::kGeneric);
  auto e = torch::randn({4, 32}), mem = torch::empty({4, 32}), v = torch::randn({4, 32});
  kernels::MemoryEdgeTile t;
  t.edge = e.data_ptr<float>();
  t.mem = mem.data_ptr<float>();
  t.recv = v.data_ptr<float>();
  t.send = v.data_ptr<float>();
  t.mem_gamma = t.mem_beta = v.data_ptr<float>();
  t.w_mem = &pm;
  t.rows = 1;
  t.senders = 4;
  t.edge_pairs = 4;
  t.w_edge = &pe;
  try {
    kernels::memory_edge_rows(t);
    FAIL() << "mixed packings were accepted";
  } catch (const std::exception& ex) {
    EXPECT_NE(std::string(ex.what()).find("same ISA"), std::string::npos) << ex.what();
  }
}

}  // namespace
}  // namespace jp::models

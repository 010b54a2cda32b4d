jp_add_library(models
  SOURCES
    simpl_options.cpp
    model_config.cpp
    model_output.cpp
    threads.cpp
    device.cpp
    precision.cpp
    layers/mlp.cpp
    layers/res1d.cpp
    layers/conv1d_kernels.cpp
    layers/conv1d_block.cpp
    layers/conv1d_train.cpp
    layers/point_aggregate_block.cpp
    layers/multihead_attention.cpp
    layers/sft_kernels.cpp
    layers/packed_linear.cpp
    layers/sft_train_kernels.cpp
    layers/sft_train.cpp
    layers/sft_layer.cpp
    simpl/actor_net.cpp
    simpl/lane_net.cpp
    simpl/fusion_net.cpp
    simpl/simpl_model.cpp
    decoders/bezier.cpp
    decoders/mlp_decoder.cpp
    decoders/multi_mlp_decoder.cpp
    decoders/anchor_transformer_decoder.cpp
    cvae/cvae_model.cpp
    model_factory.cpp
  PUBLIC_DEPS jp::core
  TORCH)
# The fused SFT kernels use 64-byte GCC vectors in always-inlined helpers inside target_clones
# functions; GCC's note that such returns would change the ABI without AVX-512 does not apply.
set_source_files_properties(layers/sft_kernels.cpp layers/conv1d_kernels.cpp
                            layers/sft_train_kernels.cpp
                            PROPERTIES COMPILE_OPTIONS -Wno-psabi)

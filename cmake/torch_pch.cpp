// Translation unit that carries the shared precompiled <torch/torch.h> (JpDependencies.cmake).

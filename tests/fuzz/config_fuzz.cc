// Fuzz target: the server's YAML config file. LoadConfigFile reads a path, so
// the bytes go to a private file first; then Validate and ServiceOptionsFor
// (which reads token files named in the config: a fuzzed name that exists is
// read like any other).

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "server/server_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path =
      "/tmp/discern_config_fuzz_" + std::to_string(::getpid()) + ".yaml";
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  discern::server::ServerConfig config;
  if (discern::server::LoadConfigFile(path, &config).ok() &&
      discern::server::Validate(config).ok()) {
    (void)discern::server::ServiceOptionsFor(config);
  }
  return 0;
}

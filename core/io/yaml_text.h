// File: core/io/yaml_text.h
//
// Checks on YAML text before yaml-cpp's YAML::Load reads it, shared by the
// intrinsics reader (core/io/intrinsics_io.cc) and the server's config file
// (server/server_config.cc).
//
// YAML::Load returns the first document of a text and drops the rest without
// a word. A line less indented than an indented first key ends that document's
// mapping and starts another one, so in
//
//     camera_matrix:
//       rows: 3
//   distortion_coefficients: ...
//
// everything after the first mapping would be lost. CheckSingleYamlDocument
// refuses such a text instead.

#ifndef DISCERN_CORE_IO_YAML_TEXT_H_
#define DISCERN_CORE_IO_YAML_TEXT_H_

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace discern::io {

// kInvalidArgument if a YAML document after the first of `text` has content
// (`what` names what the text should be, e.g. "intrinsics are one mapping"),
// or if yaml-cpp's parser reports more than 64 documents: at a stray ',' after
// a document yaml-cpp 0.7's parser stops advancing and reports empty documents
// for ever, so YAML::LoadAll would loop. A syntax error is kInvalidArgument
// with yaml-cpp's message. Empty documents after the first (a trailing '---'
// or '...') are allowed.
absl::Status CheckSingleYamlDocument(const std::string& text,
                                     absl::string_view what);

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_YAML_TEXT_H_

#include "core/io/yaml_text.h"

#include <exception>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "yaml-cpp/eventhandler.h"
#include "yaml-cpp/yaml.h"

namespace discern::io {
namespace {

// Counts the nodes of the documents yaml-cpp's parser reports.
class YamlDocumentCounter : public YAML::EventHandler {
 public:
  int nodes() const { return nodes_; }

  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override { ++nodes_; }
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t,
                const std::string&) override {
    ++nodes_;
  }
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    ++nodes_;
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    ++nodes_;
  }
  void OnMapEnd() override {}

 private:
  int nodes_ = 0;
};

}  // namespace

// YAML::LoadAll is not used: it loops where the parser stops advancing (found
// by fuzz_intrinsics, kept in tests/fuzz/regressions/intrinsics/). The
// documents are walked here a bounded number of times instead.
absl::Status CheckSingleYamlDocument(const std::string& text,
                                     absl::string_view what) {
  constexpr int kMaxDocuments = 64;
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    for (int docs = 0;; ++docs) {
      YamlDocumentCounter counter;
      if (!parser.HandleNextDocument(counter)) break;
      // YAML::Load returns the first document, so content anywhere after it
      // would be lost, also after an empty first one ("---\n---\nkey: 1").
      if (docs > 0 && counter.nodes() > 0) {
        return absl::InvalidArgumentError(absl::StrCat(
            "the YAML text holds more than one document; ", what,
            " (a line less indented than the first key, or a '---', starts "
            "another)"));
      }
      if (docs == kMaxDocuments) {
        return absl::InvalidArgumentError(
            absl::StrCat("YAML parse error: more than ", kMaxDocuments,
                         " documents after the first (yaml-cpp reports empty "
                         "documents for ever after a stray ',' or the like)"));
      }
    }
  } catch (const std::exception& e) {  // YAML::ParserException and the like
    return absl::InvalidArgumentError(
        absl::StrCat("YAML parse error: ", e.what()));
  }
  return absl::OkStatus();
}

}  // namespace discern::io

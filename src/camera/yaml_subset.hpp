// Internal: a small reader for the subset of YAML that intrinsics files use (OpenCV's
// FileStorage and ROS camera_info): block mappings and sequences by indentation, flow
// sequences `[ ... ]` that may span lines, plain, single- and double-quoted scalars, tags
// (`!!opencv-matrix`), comments, a `%YAML` directive and `---`. Anchors, aliases, flow
// mappings, block scalars and multiple documents are refused. Every node keeps its line.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace chronoscan::camera::yaml {

struct Node {
  enum class Kind { kNull, kScalar, kSequence, kMapping };
  Kind kind = Kind::kNull;
  int line = 0;        ///< 1-based line where the node starts
  std::string tag;     ///< e.g. "!!opencv-matrix"; empty when untagged
  std::string scalar;  ///< kScalar: the text, quotes removed and escapes resolved
  bool quoted = false;
  std::vector<Node> items;                            ///< kSequence
  std::vector<std::pair<std::string, Node>> entries;  ///< kMapping, in file order

  /// The value of `key` in a mapping, or nullptr.
  const Node* find(std::string_view key) const;
};

struct Document {
  Node root;              ///< a mapping (possibly empty)
  std::string directive;  ///< the first `%...` line ("%YAML:1.0"), or empty
  int last_line = 0;      ///< lines in the text
};

/// Parses `text`; throws CameraYamlError "<name>:<line>: <what>" for anything it cannot.
Document parse(std::string_view text, const std::string& name);

}  // namespace chronoscan::camera::yaml

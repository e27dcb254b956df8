// Internal to yaml_subset.cpp and yaml_flow.cpp: the parser's state. Lines are split,
// stripped of comments and indentation first (split_lines); then a recursive descent by
// indentation builds the block nodes (yaml_subset.cpp) and the flow collections
// `[ ... ]` / `{ ... }`, which may span lines (yaml_flow.cpp).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/camera/camera_yaml.hpp"
#include "yaml_subset.hpp"

namespace chronoscan::camera::yaml::detail {

constexpr int kMaxDepth = 64;

struct Line {
  int number = 0;
  int indent = 0;
  std::string content;  ///< without indentation, comment and trailing space
};

inline bool is_blank(char c) { return c == ' ' || c == '\t'; }

/// The lines still to read (`pos`), the nesting depth (bounded: hostile input) and the
/// document being built. Every failure is fail(): CameraYamlError "<name>:<line>: <what>".
struct Parser {
  const std::string& name;
  std::vector<Line> lines;
  std::size_t pos = 0;
  int depth = 0;
  Document doc;

  [[noreturn]] void fail(int line, const std::string& what) const {
    throw CameraYamlError(name + ":" + std::to_string(line) + ": " + what);
  }

  struct DepthGuard {
    Parser& p;
    explicit DepthGuard(Parser& parser, int line) : p(parser) {
      if (++p.depth > kMaxDepth) p.fail(line, "nesting too deep");
    }
    ~DepthGuard() { --p.depth; }
  };

  void split_lines(std::string_view text);
  std::string quoted(std::string_view s, std::size_t* i, int line) const;
  bool split_key(std::string_view c, int line, std::string* key, std::string_view* value) const;
  Node block(int parent_indent);
  Node sequence(int indent);
  Node mapping(int indent);
  Node item_after_dash(int indent);
  Node value(std::string_view v);
  Node scalar_value(std::string_view v, int line) const;
  Node flow_node(std::string_view* text, std::size_t* i, bool is_key);
  Node flow_collection(std::string_view* text, std::size_t* i);
  void skip_flow_space(std::string_view* text, std::size_t* i, int open_line);
};

}  // namespace chronoscan::camera::yaml::detail

// The flow collections of the YAML subset reader: `[ ... ]` and `{ ... }`, over several lines.
#include "chronoscan/common/text.hpp"
#include "yaml_parser.hpp"

namespace chronoscan::camera::yaml::detail {

Node Parser::value(std::string_view v) {
  const int line = lines[pos].number;
  switch (v[0]) {
    case '[':
    case '{': {
      std::size_t i = 0;
      Node collection = flow_collection(&v, &i);
      if (i < v.size())
        fail(lines[pos].number,
             "unexpected text after the closing bracket: " + common::quote(v.substr(i)));
      return collection;
    }
    case '&':
    case '*':
      fail(line, "anchors and aliases are not supported");
    case '|':
    case '>':
      fail(line, "block scalars ('|', '>') are not supported");
    default:
      return scalar_value(v, line);
  }
}

Node Parser::scalar_value(std::string_view v, int line) const {
  Node n;
  n.kind = Node::Kind::kScalar;
  n.line = line;
  if (v[0] == '"' || v[0] == '\'') {
    std::size_t i = 0;
    n.scalar = quoted(v, &i, line);
    n.quoted = true;
    if (!common::trim(v.substr(i)).empty())
      fail(line, "unexpected text after a quoted string: " + common::quote(v.substr(i)));
  } else {
    n.scalar = std::string(v);
  }
  return n;
}

/// Skips blanks; at the end of a line, goes on to the next (a flow collection spans lines).
void Parser::skip_flow_space(std::string_view* text, std::size_t* i, int open_line) {
  for (;;) {
    while (*i < text->size() && is_blank((*text)[*i])) ++*i;
    if (*i < text->size()) return;
    if (pos + 1 >= lines.size()) fail(open_line, "truncated: '[' or '{' is never closed");
    ++pos;
    *text = lines[pos].content;
    *i = 0;
  }
}

/// A scalar, '[ ... ]' or '{ ... }' inside a flow collection; plain scalars end at ',', a
/// closing bracket, or (a mapping's key) ": ".
Node Parser::flow_node(std::string_view* text, std::size_t* i, bool is_key) {
  const char c = (*text)[*i];
  if (c == '[' || c == '{') {
    if (is_key) fail(lines[pos].number, "a collection as a key is not supported");
    return flow_collection(text, i);
  }
  Node n;
  n.kind = Node::Kind::kScalar;
  n.line = lines[pos].number;
  if (c == '"' || c == '\'') {
    n.scalar = quoted(*text, i, n.line);
    n.quoted = true;
    return n;
  }
  std::size_t end = *i;
  while (end < text->size() &&
         std::string_view(",]}").find((*text)[end]) == std::string_view::npos &&
         !((*text)[end] == ':' &&
           (end + 1 == text->size() || is_blank((*text)[end + 1]) || (*text)[end + 1] == ',')))
    ++end;
  n.scalar = std::string(common::trim(text->substr(*i, end - *i)));
  *i = end;
  return n;
}

Node Parser::flow_collection(std::string_view* text, std::size_t* i) {
  DepthGuard guard(*this, lines[pos].number);
  const bool is_map = (*text)[*i] == '{';
  const char close = is_map ? '}' : ']';
  Node node;
  node.kind = is_map ? Node::Kind::kMapping : Node::Kind::kSequence;
  node.line = lines[pos].number;
  ++*i;
  for (;;) {
    skip_flow_space(text, i, node.line);
    if ((*text)[*i] == close) break;  // empty, or after a trailing comma
    if ((*text)[*i] == ',') fail(lines[pos].number, "empty item in a flow collection");
    Node item = flow_node(text, i, is_map);
    skip_flow_space(text, i, node.line);
    if (is_map) {
      if ((*text)[*i] != ':') fail(lines[pos].number, "expected ':' after a key in '{ ... }'");
      ++*i;
      skip_flow_space(text, i, node.line);
      Node value;
      value.line = lines[pos].number;
      if ((*text)[*i] != ',' && (*text)[*i] != '}') value = flow_node(text, i, false);
      for (const auto& [k, existing] : node.entries)
        if (k == item.scalar) fail(value.line, "duplicate key " + common::quote(k));
      node.entries.emplace_back(item.scalar, std::move(value));
      skip_flow_space(text, i, node.line);
    } else {
      node.items.push_back(std::move(item));
    }
    if ((*text)[*i] == close) break;
    if ((*text)[*i] != ',')
      fail(lines[pos].number,
           std::string("expected ',' or '") + close + "', got " + common::quote(text->substr(*i)));
    ++*i;
  }
  ++*i;
  return node;
}

}  // namespace chronoscan::camera::yaml::detail

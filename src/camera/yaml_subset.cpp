// The YAML subset reader of intrinsics files (yaml_subset.hpp): lines are split, stripped of
// comments and indentation first; then a recursive descent by indentation builds the nodes.
#include "yaml_subset.hpp"

#include <cstdio>

#include "chronoscan/common/text.hpp"
#include "yaml_parser.hpp"

namespace chronoscan::camera::yaml {

namespace detail {

namespace {

/// `s` up to a comment: '#' at the start or after a blank, outside quotes.
std::string_view strip_comment(std::string_view s) {
  char quote = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    const bool token_start =
        i == 0 || is_blank(s[i - 1]) || s[i - 1] == '[' || s[i - 1] == ',' || s[i - 1] == '{';
    if (quote == '"') {
      if (c == '\\')
        ++i;
      else if (c == '"')
        quote = 0;
    } else if (quote == '\'') {
      if (c == '\'' && i + 1 < s.size() && s[i + 1] == '\'')
        ++i;
      else if (c == '\'')
        quote = 0;
    } else if ((c == '"' || c == '\'') && token_start) {
      quote = c;
    } else if (c == '#' && (i == 0 || is_blank(s[i - 1]))) {
      return s.substr(0, i);
    }
  }
  return s;
}

bool is_sequence_item(std::string_view c) { return c == "-" || c.rfind("- ", 0) == 0; }

}  // namespace

void Parser::split_lines(std::string_view text) {
  bool content_seen = false, document_started = false;
  int number = 0;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(start, end - start);
    start = end + 1;
    ++number;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    for (const char c : raw) {
      const auto u = static_cast<unsigned char>(c);
      if ((u < 0x20 && c != '\t') || u == 0x7f) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", u);
        fail(number, std::string("control character ") + hex);
      }
    }
    const std::size_t indent = raw.find_first_not_of(' ');
    if (indent == std::string_view::npos) continue;
    const std::string_view content = common::trim(strip_comment(raw.substr(indent)));
    if (content.empty()) continue;
    if (raw[indent] == '\t') fail(number, "tab in indentation");
    if (!content_seen && indent == 0 && content[0] == '%') {
      if (doc.directive.empty()) doc.directive = std::string(content);
      continue;
    }
    if (indent == 0 && (content == "---" || content.rfind("--- ", 0) == 0)) {
      if (content_seen || document_started) fail(number, "a second document ('---')");
      if (content != "---") fail(number, "content after '---' is not supported");
      document_started = true;
      continue;
    }
    if (indent == 0 && content == "...") break;
    content_seen = true;
    lines.push_back({number, static_cast<int>(indent), std::string(content)});
  }
  doc.last_line = number;
}

std::string Parser::quoted(std::string_view s, std::size_t* i, int line) const {
  const char q = s[*i];
  std::string out;
  for (std::size_t k = *i + 1; k < s.size(); ++k) {
    const char c = s[k];
    if (q == '\'' && c == '\'') {
      if (k + 1 < s.size() && s[k + 1] == '\'') {
        out += '\'';
        ++k;
        continue;
      }
      *i = k + 1;
      return out;
    }
    if (q == '"' && c == '"') {
      *i = k + 1;
      return out;
    }
    if (q == '"' && c == '\\') {
      static constexpr std::string_view kFrom = "\\\"/nt", kTo = "\\\"/\n\t";
      if (++k == s.size()) break;
      const std::size_t e = kFrom.find(s[k]);
      if (e == std::string_view::npos)
        fail(line, "unsupported escape " + common::quote(s.substr(k - 1, 2)));
      out += kTo[e];
      continue;
    }
    out += c;
  }
  fail(line, "unclosed quote in " + common::quote(s.substr(*i)));
}

bool Parser::split_key(std::string_view c, int line, std::string* key,
                       std::string_view* value) const {
  std::size_t colon = std::string_view::npos;
  if (c[0] == '"' || c[0] == '\'') {
    std::size_t i = 0;
    *key = quoted(c, &i, line);
    if (i >= c.size() || c[i] != ':' || (i + 1 < c.size() && !is_blank(c[i + 1]))) return false;
    colon = i;
  } else if (c[0] == '[' || c[0] == '{') {
    return false;
  } else {
    for (std::size_t i = 0; i < c.size() && colon == std::string_view::npos; ++i)
      if (c[i] == ':' && (i + 1 == c.size() || is_blank(c[i + 1]))) colon = i;
    if (colon == std::string_view::npos) return false;
    *key = std::string(common::trim(c.substr(0, colon)));
    if (key->empty()) fail(line, "empty key");
  }
  *value = common::trim(c.substr(colon + 1));
  return true;
}

Node Parser::block(int parent_indent) {
  const Line& l = lines[pos];
  if (l.indent <= parent_indent) fail(l.number, "expected an indented value");
  if (is_sequence_item(l.content)) return sequence(l.indent);
  std::string key;
  std::string_view v;
  if (split_key(l.content, l.number, &key, &v)) return mapping(l.indent);
  Node n = value(l.content);
  ++pos;
  return n;
}

Node Parser::sequence(int indent) {
  DepthGuard guard(*this, lines[pos].number);
  Node seq;
  seq.kind = Node::Kind::kSequence;
  seq.line = lines[pos].number;
  while (pos < lines.size() && lines[pos].indent == indent && is_sequence_item(lines[pos].content))
    seq.items.push_back(item_after_dash(indent));
  if (pos < lines.size() && lines[pos].indent > indent)
    fail(lines[pos].number, "unexpected indentation");
  return seq;
}

/// One "- ..." item: its text is re-read as a line indented past the dash, so that
/// "- key: v" starts a mapping that the next lines at that indentation continue.
Node Parser::item_after_dash(int indent) {
  Line& l = lines[pos];
  const std::size_t after = l.content.find_first_not_of(' ', 1);
  if (after == std::string::npos) {
    ++pos;
    if (pos < lines.size() && lines[pos].indent > indent) return block(indent);
    Node null;
    null.line = l.number;
    return null;
  }
  const std::string rest = l.content.substr(after);
  l.indent = indent + static_cast<int>(after);
  l.content = rest;
  return block(indent);
}

Node Parser::mapping(int indent) {
  DepthGuard guard(*this, lines[pos].number);
  Node map;
  map.kind = Node::Kind::kMapping;
  map.line = lines[pos].number;
  while (pos < lines.size() && lines[pos].indent == indent) {
    const Line& l = lines[pos];
    if (is_sequence_item(l.content)) fail(l.number, "a sequence item where 'key: value' belongs");
    std::string key;
    std::string_view v;
    if (!split_key(l.content, l.number, &key, &v))
      fail(l.number, "expected 'key: value', got " + common::quote(l.content));
    for (const auto& [k, existing] : map.entries)
      if (k == key)
        fail(l.number, "duplicate key " + common::quote(key) + " (first on line " +
                           std::to_string(existing.line) + ")");
    std::string tag;
    if (!v.empty() && v[0] == '!') {
      const std::size_t end = v.find_first_of(" \t");
      tag = std::string(v.substr(0, end));
      v = end == std::string_view::npos ? std::string_view() : common::trim(v.substr(end));
    }
    const int line = l.number;
    Node child;
    if (!v.empty()) {
      child = value(v);
      ++pos;
    } else if (++pos < lines.size() && lines[pos].indent > indent) {
      child = block(indent);
    } else if (pos < lines.size() && lines[pos].indent == indent &&
               is_sequence_item(lines[pos].content)) {
      child = sequence(indent);
    }
    child.line = line;
    child.tag = tag;
    map.entries.emplace_back(std::move(key), std::move(child));
    if (pos < lines.size() && lines[pos].indent > indent)
      fail(lines[pos].number, "unexpected indentation");
  }
  return map;
}

}  // namespace detail

const Node* Node::find(std::string_view key) const {
  for (const auto& [k, v] : entries)
    if (k == key) return &v;
  return nullptr;
}

Document parse(std::string_view text, const std::string& name) {
  detail::Parser p{name, {}, 0, 0, {}};
  p.split_lines(text);
  p.doc.root.kind = Node::Kind::kMapping;
  p.doc.root.line = 1;
  if (p.lines.empty()) return std::move(p.doc);
  p.doc.root = p.block(-1);
  if (p.pos < p.lines.size()) p.fail(p.lines[p.pos].number, "unexpected indentation");
  return std::move(p.doc);
}

}  // namespace chronoscan::camera::yaml

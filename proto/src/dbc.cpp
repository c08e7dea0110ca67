#include "rig/proto/dbc.h"

#include <cfloat>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "rig/base/input_error.h"

namespace rig::proto::dbc {
namespace {

struct Token {
  enum Kind : uint8_t { ident, number, string, punct, end } kind = end;
  std::string text;  ///< identifier / number text, string contents (unescaped), punctuation char
  int line = 0;
  bool line_start = false;  ///< first token on its line
};

bool ident_start(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
}
bool ident_char(char c) {
  return ident_start(c) || (c >= '0' && c <= '9');
}
bool digit(char c) {
  return c >= '0' && c <= '9';
}

std::vector<Token> lex(std::string_view s, const std::string& file) {
  std::vector<Token> out;
  int line = 1;
  bool at_line_start = true;
  size_t i = s.starts_with("\xEF\xBB\xBF") ? 3 : 0;  // a UTF-8 byte order mark (Windows editors)
  auto fail = [&](int ln, const std::string& what) -> void {
    throw InputError(file + ":" + std::to_string(ln) + ": " + what);
  };
  while (i < s.size()) {
    const char c = s[i];
    if (c == '\n') {
      ++line, ++i, at_line_start = true;
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
      ++i;
      continue;
    }
    Token t;
    t.line = line;
    t.line_start = at_line_start;
    at_line_start = false;
    if (c == '"') {
      t.kind = Token::string;
      const int start_line = line;
      ++i;
      for (;;) {
        if (i >= s.size())
          fail(start_line, "string not closed (no '\"' before the end of the file); close it");
        const char d = s[i++];
        if (d == '"') break;
        if (d == '\\' && i < s.size() && (s[i] == '"' || s[i] == '\\')) {
          t.text.push_back(s[i++]);
          continue;
        }
        if (d == '\n') ++line;
        t.text.push_back(d);
      }
    } else if (ident_start(c)) {
      t.kind = Token::ident;
      const size_t b = i;
      while (i < s.size() && ident_char(s[i])) ++i;
      t.text = std::string(s.substr(b, i - b));
    } else if (digit(c) || ((c == '-' || c == '+' || c == '.') && i + 1 < s.size() &&
                            (digit(s[i + 1]) || (s[i + 1] == '.' && c != '.')))) {
      t.kind = Token::number;
      const size_t b = i;
      ++i;
      while (i < s.size() && (digit(s[i]) || s[i] == '.')) ++i;
      if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
        size_t j = i + 1;
        if (j < s.size() && (s[j] == '+' || s[j] == '-')) ++j;
        if (j < s.size() && digit(s[j])) {
          i = j;
          while (i < s.size() && digit(s[i])) ++i;
        }
      }
      t.text = std::string(s.substr(b, i - b));
    } else if (std::string_view(":;|@()[],+-").find(c) != std::string_view::npos) {
      t.kind = Token::punct;
      t.text = std::string(1, c);
      ++i;
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned char>(c));
      fail(line,
           std::string("unexpected character ") + hex +
               " outside a string; DBC text is identifiers, numbers, \"strings\" and :;|@()[],+-");
    }
    out.push_back(std::move(t));
  }
  Token e;
  e.line = line;
  e.line_start = true;
  out.push_back(e);
  return out;
}

const std::set<std::string, std::less<>>& keywords() {
  static const std::set<std::string, std::less<>> k = {"VERSION",       "NS_",
                                                       "BS_",           "BU_",
                                                       "BO_",           "SG_",
                                                       "CM_",           "VAL_TABLE_",
                                                       "VAL_",          "BA_DEF_",
                                                       "BA_DEF_DEF_",   "BA_",
                                                       "BO_TX_BU_",     "SIG_VALTYPE_",
                                                       "SG_MUL_VAL_",   "EV_",
                                                       "ENVVAR_DATA_",  "SGTYPE_",
                                                       "SIG_GROUP_",    "BA_DEF_REL_",
                                                       "BA_REL_",       "BA_DEF_DEF_REL_",
                                                       "SIG_TYPE_REF_", "SGTYPE_VAL_",
                                                       "CAT_DEF_",      "CAT_",
                                                       "FILTER",        "NS_DESC_",
                                                       "EV_DATA_",      "BA_DEF_SGTYPE_",
                                                       "BA_SGTYPE_",    "SIG_TYPE_REF_"};
  return k;
}

class Parser {
 public:
  Parser(std::string_view text, const std::string& file) : file_(file), t_(lex(text, file)) {
    db_.file = file;
    // Lines holding identifiers only: the NS_ list.
    for (const auto& tk : t_)
      if (tk.kind != Token::ident && tk.kind != Token::end) not_ident_lines_.insert(tk.line);
  }

  Database run() {
    while (peek().kind != Token::end) statement();
    finish();
    return std::move(db_);
  }

 private:
  const Token& peek(size_t k = 0) const { return t_[std::min(i_ + k, t_.size() - 1)]; }
  const Token& next() {
    const Token& t = t_[i_];
    if (i_ + 1 < t_.size()) ++i_;
    return t;
  }
  [[noreturn]] void fail(int line, const std::string& what) const {
    throw InputError(file_ + ":" + std::to_string(line) + ": " + what);
  }
  static std::string shown(const Token& t) {
    switch (t.kind) {
      case Token::end:
        return "the end of the file";
      case Token::string:
        return "\"" + t.text + "\"";
      default:
        return "'" + t.text + "'";
    }
  }
  void expect_punct(char c, const char* where) {
    const Token& t = next();
    if (t.kind != Token::punct || t.text[0] != c)
      fail(t.line,
           std::string("expected '") + c + "' " + where + ", got " + shown(t) + "; fix the line");
  }
  bool accept_punct(char c) {
    if (peek().kind == Token::punct && peek().text[0] == c) {
      next();
      return true;
    }
    return false;
  }
  std::string expect_ident(const char* what) {
    const Token& t = next();
    if (t.kind != Token::ident) fail(t.line, std::string("expected ") + what + ", got " + shown(t));
    return t.text;
  }
  std::string expect_string(const char* what) {
    const Token& t = next();
    if (t.kind != Token::string)
      fail(t.line, std::string("expected ") + what + " (a \"quoted string\"), got " + shown(t));
    return t.text;
  }
  double expect_double(const char* what) {
    const Token& t = next();
    if (t.kind != Token::number)
      fail(t.line, std::string("expected ") + what + ", got " + shown(t));
    char* end = nullptr;
    const double v = std::strtod(t.text.c_str(), &end);
    if (end != t.text.c_str() + t.text.size() || !std::isfinite(v))
      fail(t.line, std::string(what) + " '" + t.text + "' is not a finite number");
    return v;
  }
  int64_t expect_int(const char* what, int64_t lo, int64_t hi) {
    const Token& t = next();
    if (t.kind != Token::number)
      fail(t.line, std::string("expected ") + what + " (an integer), got " + shown(t));
    std::string_view v = t.text;
    if (!v.empty() && v[0] == '+') v.remove_prefix(1);
    int64_t x = 0;
    const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
    if (r.ec != std::errc() || r.ptr != v.data() + v.size())
      fail(t.line, std::string(what) + " '" + t.text + "' is not an integer");
    if (x < lo || x > hi)
      fail(t.line, std::string(what) + " " + t.text + " is out of range; use " +
                       std::to_string(lo) + ".." + std::to_string(hi));
    return x;
  }
  /// Skips to the ';' that ends the statement, or to the next line that
  /// starts with a keyword (statements without ';' end at their line).
  void skip_statement() {
    while (peek().kind != Token::end) {
      const Token& t = peek();
      if (t.kind == Token::punct && t.text[0] == ';') {
        next();
        return;
      }
      if (t.line_start && t.kind == Token::ident && keywords().count(t.text)) return;
      next();
    }
  }
  void expect_end(const char* what) {
    const Token& t = next();
    if (t.kind != Token::punct || t.text[0] != ';')
      fail(t.line, std::string("expected ';' to end ") + what + ", got " + shown(t) +
                       "; end the statement with ';'");
  }

  Message* find_message(uint32_t raw_id) {
    for (auto& m : db_.messages)
      if (m.id == (raw_id & ~kExtendedIdFlag) && m.extended == ((raw_id & kExtendedIdFlag) != 0))
        return &m;
    return nullptr;
  }
  Signal* find_signal(Message* m, std::string_view name) {
    if (!m) return nullptr;
    for (auto& s : m->signals)
      if (s.name == name) return &s;
    return nullptr;
  }
  uint32_t expect_message_id() {
    return static_cast<uint32_t>(expect_int("message id", 0, 0xFFFFFFFFll));
  }

  void statement() {
    const Token& kw = next();
    if (kw.kind != Token::ident)
      fail(kw.line, "expected a section keyword (BO_, SG_, CM_, BA_, VAL_, ...), got " + shown(kw) +
                        "; fix or remove the line");
    const std::string k = kw.text;
    const int line = kw.line;
    if (k == "VERSION") {
      db_.version = expect_string("the version");
    } else if (k == "NS_") {
      accept_punct(':');
      while (peek().kind == Token::ident && !not_ident_lines_.count(peek().line)) next();
    } else if (k == "BS_") {
      accept_punct(':');
      while (peek().kind != Token::end && !peek().line_start) next();
    } else if (k == "BU_") {
      accept_punct(':');
      while (peek().kind == Token::ident && peek().line == line) db_.nodes.push_back(next().text);
    } else if (k == "BO_") {
      message(line);
    } else if (k == "SG_") {
      signal(line);
    } else if (k == "CM_") {
      comment();
    } else if (k == "VAL_TABLE_") {
      const std::string name = expect_ident("the value table's name");
      db_.value_tables[name] = value_list("VAL_TABLE_");
    } else if (k == "VAL_") {
      if (peek().kind != Token::number) return skip_statement();  // environment variable
      Message* m = find_message(expect_message_id());
      Signal* s = find_signal(m, expect_ident("the signal's name"));
      auto v = value_list("VAL_");
      if (s) s->values = std::move(v);
    } else if (k == "BA_DEF_") {
      attribute_def();
    } else if (k == "BA_DEF_DEF_") {
      const std::string name = expect_string("the attribute's name");
      const Token& v = next();
      if (v.kind != Token::number && v.kind != Token::string)
        fail(v.line, "expected the default value of attribute \"" + name + "\", got " + shown(v));
      defaults_[name] = v.text;
      expect_end("BA_DEF_DEF_");
    } else if (k == "BA_") {
      attribute();
    } else if (k == "BO_TX_BU_") {
      Message* m = find_message(expect_message_id());
      expect_punct(':', "after BO_TX_BU_'s message id");
      std::vector<std::string> tx;
      while (peek().kind == Token::ident || (peek().kind == Token::punct && peek().text[0] == ','))
        if (const Token& t = next(); t.kind == Token::ident) tx.push_back(t.text);
      expect_end("BO_TX_BU_");
      if (m) m->senders = std::move(tx);
    } else if (k == "SIG_VALTYPE_") {
      valtype(line);
    } else if (k == "SG_MUL_VAL_") {
      mul_val(line);
    } else {
      skip_statement();  // EV_, ENVVAR_DATA_, SGTYPE_, SIG_GROUP_, BA_DEF_REL_, ...
    }
  }

  void message(int line) {
    const uint32_t raw = expect_message_id();
    Message m;
    m.line = line;
    m.name = expect_ident("the message's name");
    expect_punct(':', "after the message's name");
    m.size = static_cast<uint32_t>(expect_int("the message's size in bytes", 0, kMaxMessageBytes));
    m.transmitter = peek().kind == Token::ident && peek().line == line ? next().text : "";
    if (raw == 0xC0000000u) {  // VECTOR__INDEPENDENT_SIG_MSG: signals in no frame
      current_ = nullptr;
      skipping_ = true;
      return;
    }
    skipping_ = false;
    m.extended = (raw & kExtendedIdFlag) != 0;
    m.id = raw & ~kExtendedIdFlag;
    if (m.extended && m.id > 0x1FFFFFFFu)
      fail(line, "message " + m.name + ": id " + std::to_string(raw) +
                     " is beyond 29 bits; a 29-bit id is 2147483648 + id (0 .. 0x1FFFFFFF)");
    if (!m.extended && m.id > 0x7FFu)
      fail(line, "message " + m.name + ": id " + std::to_string(raw) +
                     " is beyond 11 bits; for a 29-bit id add 2147483648 (bit 31)");
    for (const auto& o : db_.messages) {
      if (o.id == m.id && o.extended == m.extended)
        fail(line, "message " + m.name + ": id " + std::to_string(raw) + " is already message " +
                       o.name + " (line " + std::to_string(o.line) +
                       "); give each message its own id");
      if (o.name == m.name)
        fail(line, "message name " + m.name + " is already used on line " + std::to_string(o.line) +
                       "; rename one");
    }
    db_.messages.push_back(std::move(m));
    current_ = &db_.messages.back();
  }

  void signal(int line) {
    Signal s;
    s.line = line;
    s.name = expect_ident("the signal's name");
    if (peek().kind == Token::ident) {
      const Token& t = next();
      const std::string& m = t.text;
      if (m == "M") {
        s.is_multiplexer = true;
      } else if (m.size() >= 2 && m[0] == 'm' && digit(m[1])) {
        size_t j = 1;
        uint64_t v = 0;
        while (j < m.size() && digit(m[j])) {
          if (v > (UINT64_MAX - 9) / 10)
            fail(line, "multiplexer value in '" + m + "' is too large");
          v = v * 10 + static_cast<uint64_t>(m[j++] - '0');
        }
        if (j == m.size() - 1 && m[j] == 'M')
          s.is_multiplexer = true;
        else if (j != m.size())
          fail(line, "signal " + s.name + ": multiplexer indicator '" + m +
                         "' is not M, mN or mNM; fix it");
        s.mux_values.push_back({v, v});
        s.mux_switch = "?";  // resolved at the end (the message's multiplexer, or SG_MUL_VAL_)
      } else {
        fail(line, "signal " + s.name + ": multiplexer indicator '" + m +
                       "' is not M, mN or mNM; fix it");
      }
    }
    expect_punct(':', "after the signal's name");
    s.start_bit = static_cast<uint32_t>(expect_int("the start bit", 0, 8 * kMaxMessageBytes - 1));
    expect_punct('|', "between the start bit and the length");
    s.length = static_cast<uint32_t>(expect_int("the signal length", 1, 64));
    expect_punct('@', "before the byte order");
    const int64_t order = expect_int("the byte order (0 Motorola, 1 Intel)", 0, 1);
    s.order = order == 1 ? ByteOrder::intel : ByteOrder::motorola;
    const Token& sign = next();
    if (sign.kind != Token::punct || (sign.text[0] != '+' && sign.text[0] != '-'))
      fail(sign.line, "signal " + s.name + ": expected '+' (unsigned) or '-' (signed) after @" +
                          std::to_string(order) + ", got " + shown(sign));
    s.is_signed = sign.text[0] == '-';
    expect_punct('(', "before the factor");
    s.factor = expect_double("the factor");
    expect_punct(',', "between the factor and the offset");
    s.offset = expect_double("the offset");
    expect_punct(')', "after the offset");
    expect_punct('[', "before the minimum");
    s.minimum = expect_double("the minimum");
    expect_punct('|', "between the minimum and the maximum");
    s.maximum = expect_double("the maximum");
    expect_punct(']', "after the maximum");
    s.unit = expect_string("the unit");
    while (peek().line == line &&
           (peek().kind == Token::ident || (peek().kind == Token::punct && peek().text[0] == ',')))
      if (const Token& t = next(); t.kind == Token::ident && t.text != "Vector__XXX")
        s.receivers.push_back(t.text);
    if (s.factor == 0)
      fail(line, "signal " + s.name + ": factor 0 makes every value the offset; give the scale");
    if (skipping_) return;
    if (!current_) fail(line, "SG_ " + s.name + " comes before any BO_; put it under its message");
    if (find_signal(current_, s.name))
      fail(line,
           "signal " + s.name + " appears twice in message " + current_->name + "; rename one");
    current_->signals.push_back(std::move(s));
  }

  void comment() {
    const Token& t = peek();
    if (t.kind == Token::string) {
      db_.comment = next().text;
    } else {
      const std::string obj = expect_ident("BU_, BO_, SG_ or EV_ (or the comment string)");
      if (obj == "BO_") {
        Message* m = find_message(expect_message_id());
        std::string c = expect_string("the comment");
        if (m) m->comment = std::move(c);
      } else if (obj == "SG_") {
        Message* m = find_message(expect_message_id());
        Signal* s = find_signal(m, expect_ident("the signal's name"));
        std::string c = expect_string("the comment");
        if (s) s->comment = std::move(c);
      } else if (obj == "BU_" || obj == "EV_") {
        expect_ident("the name");
        expect_string("the comment");
      } else {
        fail(t.line, "CM_ " + obj + ": unknown object; use BU_, BO_, SG_, EV_ or a bare string");
      }
    }
    expect_end("CM_");
  }

  std::vector<std::pair<int64_t, std::string>> value_list(const char* what) {
    std::vector<std::pair<int64_t, std::string>> v;
    while (peek().kind == Token::number) {
      const Token& n = peek();
      double x = expect_double("a raw value");
      if (x != std::floor(x) || std::fabs(x) > 9.2e18)
        fail(n.line, std::string(what) + ": raw value " + n.text + " is not an integer");
      v.emplace_back(static_cast<int64_t>(x), expect_string("the value's meaning"));
    }
    expect_end(what);
    return v;
  }

  void attribute_def() {
    AttributeDef d;
    if (peek().kind == Token::ident) d.object = next().text;
    d.name = expect_string("the attribute's name");
    d.type = expect_ident("the attribute's type (INT, HEX, FLOAT, STRING, ENUM)");
    while (peek().kind != Token::end && !(peek().kind == Token::punct && peek().text[0] == ';')) {
      if (peek().line_start && peek().kind == Token::ident && keywords().count(peek().text))
        fail(peek().line, "BA_DEF_ \"" + d.name + "\" is not ended by ';'; end it with ';'");
      const Token& t = next();
      if (t.kind == Token::string) d.items.push_back(t.text);
    }
    expect_end("BA_DEF_");
    db_.attribute_defs.push_back(std::move(d));
  }

  void attribute() {
    const std::string name = expect_string("the attribute's name");
    std::map<std::string, std::string>* target = &db_.attributes;
    std::map<std::string, std::string> sink;
    if (peek().kind == Token::ident) {
      const std::string obj = next().text;
      if (obj == "BO_") {
        Message* m = find_message(expect_message_id());
        target = m ? &m->attributes : &sink;
      } else if (obj == "SG_") {
        Message* m = find_message(expect_message_id());
        Signal* s = find_signal(m, expect_ident("the signal's name"));
        target = s ? &s->attributes : &sink;
      } else if (obj == "BU_" || obj == "EV_") {
        expect_ident("the name");
        target = &sink;
      } else {
        fail(peek().line,
             "BA_ \"" + name + "\" " + obj + ": unknown object; use BU_, BO_, SG_ or EV_");
      }
    }
    const Token& v = next();
    if (v.kind != Token::number && v.kind != Token::string)
      fail(v.line, "expected the value of attribute \"" + name + "\", got " + shown(v));
    std::string value = v.text;
    for (const auto& d : db_.attribute_defs)
      if (d.name == name && d.type == "ENUM" && v.kind == Token::number) {
        const double x = std::strtod(value.c_str(), nullptr);
        if (x >= 0 && x < static_cast<double>(d.items.size()) && x == std::floor(x))
          value = d.items[static_cast<size_t>(x)];
      }
    (*target)[name] = value;
    expect_end("BA_");
  }

  void valtype(int line) {
    Message* m = find_message(expect_message_id());
    const std::string sig = expect_ident("the signal's name");
    accept_punct(':');
    const int64_t t = expect_int("the value type (0 integer, 1 float32, 2 double)", 0, 2);
    expect_end("SIG_VALTYPE_");
    Signal* s = find_signal(m, sig);
    if (!s)
      fail(line,
           "SIG_VALTYPE_ names signal " + sig +
               (m ? " which message " + m->name + " lacks" : " of a message that is not defined") +
               "; fix the id or the name");
    s->type = t == 0 ? ValueType::integer : t == 1 ? ValueType::float32 : ValueType::float64;
    const uint32_t need = t == 1 ? 32 : 64;
    if (t != 0 && s->length != need)
      fail(line, "signal " + sig + " is " + std::to_string(s->length) + " bits but SIG_VALTYPE_ " +
                     std::to_string(t) + " (" + (t == 1 ? "float32" : "double") + ") needs " +
                     std::to_string(need) + "; fix the length or the type");
  }

  void mul_val(int line) {
    Message* m = find_message(expect_message_id());
    const std::string sig = expect_ident("the multiplexed signal's name");
    const std::string sw = expect_ident("the multiplexer's name");
    std::vector<MuxRange> ranges;
    for (;;) {
      const int64_t lo = expect_int("a multiplexer range start", 0, INT64_MAX);
      int64_t hi = 0;
      const Token& t = peek();
      if (t.kind == Token::number && t.text[0] == '-') {  // "3-5" lexes as 3, -5
        next();
        hi = -std::strtoll(t.text.c_str(), nullptr, 10);
      } else {
        expect_punct('-', "inside a range lo-hi");
        hi = expect_int("a multiplexer range end", 0, INT64_MAX);
      }
      if (hi < lo)
        fail(t.line, "SG_MUL_VAL_ " + sig + ": range " + std::to_string(lo) + "-" +
                         std::to_string(hi) + " is empty; write lo-hi with lo <= hi");
      ranges.push_back({static_cast<uint64_t>(lo), static_cast<uint64_t>(hi)});
      if (!accept_punct(',')) break;
    }
    expect_end("SG_MUL_VAL_");
    Signal* s = find_signal(m, sig);
    if (!s || !find_signal(m, sw))
      fail(line, "SG_MUL_VAL_ names " + (s ? "multiplexer " + sw : "signal " + sig) +
                     (m ? ", which message " + m->name + " lacks" : " of an undefined message") +
                     "; fix the id or the name");
    s->mux_switch = sw;
    s->mux_values = std::move(ranges);
    mul_set_.insert({m->name, sig});
  }

  void finish() {
    for (auto& m : db_.messages) {
      for (const auto& d : db_.attribute_defs)
        if (d.object == "BO_" && defaults_.count(d.name) && !m.attributes.count(d.name))
          m.attributes[d.name] = defaults_[d.name];
      std::vector<const Signal*> muxers;
      for (const auto& s : m.signals)
        if (s.is_multiplexer && s.mux_switch.empty()) muxers.push_back(&s);
      for (auto& s : m.signals) {
        (void)bit_field(s, m.size, file_);
        if (s.mux_switch != "?" || mul_set_.count({m.name, s.name})) continue;
        if (muxers.size() != 1)
          fail(s.line, "signal " + s.name + " is multiplexed (m" +
                           std::to_string(s.mux_values[0].lo) + ") but message " + m.name +
                           " has " +
                           (muxers.empty() ? "no multiplexer signal; mark one M"
                                           : std::to_string(muxers.size()) +
                                                 " multiplexers; say which with SG_MUL_VAL_"));
        s.mux_switch = muxers[0]->name;
      }
      for (const auto& s : m.signals) {
        if (s.mux_switch.empty()) continue;
        const Signal* w = m.signal(s.mux_switch);
        if (!w || w == &s || !w->is_multiplexer)
          fail(s.line, "signal " + s.name + " depends on " + s.mux_switch +
                           ", which is not a multiplexer (M or mNM); mark it or fix SG_MUL_VAL_");
        if (w->type != ValueType::integer)
          fail(w->line, "multiplexer " + w->name + " is a float; a multiplexer must be an integer");
      }
    }
  }

  std::string file_;
  std::vector<Token> t_;
  size_t i_ = 0;
  Database db_;
  Message* current_ = nullptr;
  bool skipping_ = false;
  std::set<int> not_ident_lines_;
  std::map<std::string, std::string> defaults_;
  std::set<std::pair<std::string, std::string>> mul_set_;  ///< (message, signal) set by SG_MUL_VAL_
};

}  // namespace

const Signal* Message::signal(std::string_view n) const {
  for (const auto& s : signals)
    if (s.name == n) return &s;
  return nullptr;
}

double Message::cycle_time_ms() const {
  auto it = attributes.find("GenMsgCycleTime");
  return it == attributes.end() ? 0.0 : std::strtod(it->second.c_str(), nullptr);
}

bool Message::fd() const {
  auto it = attributes.find("VFrameFormat");
  return it != attributes.end() && it->second.find("FD") != std::string::npos;
}

const Message* Database::message(std::string_view n) const {
  for (const auto& m : messages)
    if (m.name == n) return &m;
  return nullptr;
}

const Message* Database::message(uint32_t id, bool extended) const {
  for (const auto& m : messages)
    if (m.id == id && m.extended == extended) return &m;
  return nullptr;
}

Database parse_dbc(std::string_view text, const std::string& file) {
  // The message list must not move while the parser holds pointers into it.
  Parser p(text, file);
  return p.run();
}

Database read_dbc(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot read the DBC file; check the path (imu_dbc)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_dbc(ss.str(), file.string());
}

BitField bit_field(const Signal& s, uint32_t message_bytes, const std::string& file) {
  BitField f;
  uint32_t first = 0, last = 0;
  if (s.order == ByteOrder::intel) {
    first = s.start_bit / 8;
    last = (s.start_bit + s.length - 1) / 8;
    f.shift = static_cast<uint8_t>(s.start_bit % 8);
  } else {
    const uint32_t msb = (s.start_bit / 8) * 8 + (7 - s.start_bit % 8);  // big-endian bit index
    const uint32_t lsb = msb + s.length - 1;
    first = msb / 8;
    last = lsb / 8;
    f.shift = static_cast<uint8_t>(8 * (last - first + 1) - 1 - (lsb - 8 * first));
    f.big_endian = true;
  }
  if (last >= message_bytes)
    throw InputError(file + ":" + std::to_string(s.line) + ": signal " + s.name + " (start bit " +
                     std::to_string(s.start_bit) + ", " + std::to_string(s.length) + " bits, " +
                     (s.order == ByteOrder::intel ? "Intel" : "Motorola") + ") needs byte " +
                     std::to_string(last) + " but its message has " +
                     std::to_string(message_bytes) +
                     " bytes; fix the start bit, the length or the message size");
  f.first_byte = static_cast<uint8_t>(first);
  f.nbytes = static_cast<uint8_t>(last - first + 1);
  f.mask = s.length == 64 ? ~uint64_t{0} : (uint64_t{1} << s.length) - 1;
  return f;
}

CompiledSignal compile_signal(const Database& db, const Message& m, const Signal& s) {
  CompiledSignal c;
  c.field = bit_field(s, m.size, db.file);
  c.type = s.type;
  c.is_signed = s.is_signed;
  c.length = static_cast<uint8_t>(s.length);
  c.message_bytes = static_cast<uint8_t>(m.size);
  c.factor = s.factor;
  c.offset = s.offset;
  const Signal* cur = &s;
  while (!cur->mux_switch.empty()) {
    if (c.mux_depth == CompiledSignal::kMaxMuxDepth)
      throw InputError(db.file + ":" + std::to_string(s.line) + ": signal " + s.name +
                       " sits under more than " + std::to_string(CompiledSignal::kMaxMuxDepth) +
                       " multiplexers (or in a loop of them); flatten the multiplexing");
    const Signal* w = m.signal(cur->mux_switch);
    MuxCondition& mc = c.mux[c.mux_depth++];
    mc.field = bit_field(*w, m.size, db.file);
    if (cur->mux_values.size() > MuxCondition::kMaxRanges)
      throw InputError(db.file + ":" + std::to_string(cur->line) + ": signal " + cur->name +
                       " has " + std::to_string(cur->mux_values.size()) +
                       " multiplexer ranges; at most " + std::to_string(MuxCondition::kMaxRanges) +
                       " are supported (merge adjacent ranges)");
    for (const auto& r : cur->mux_values) mc.ranges[mc.nranges++] = r;
    cur = w;
  }
  return c;
}

namespace {
/// The raw values a field can carry, [lo, hi].
std::pair<double, double> raw_range(const CompiledSignal& c) {
  if (c.type == ValueType::float32) return {-FLT_MAX, FLT_MAX};
  if (c.type == ValueType::float64) return {-DBL_MAX, DBL_MAX};
  if (c.is_signed) return {-std::ldexp(1.0, c.length - 1), std::ldexp(1.0, c.length - 1) - 1};
  return {0.0, std::ldexp(1.0, c.length) - 1};
}
}  // namespace

double CompiledSignal::physical_min() const {
  const auto [lo, hi] = raw_range(*this);
  return std::min(lo * factor, hi * factor) + offset;
}

double CompiledSignal::physical_max() const {
  const auto [lo, hi] = raw_range(*this);
  return std::max(lo * factor, hi * factor) + offset;
}

}  // namespace rig::proto::dbc

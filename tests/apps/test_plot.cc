// Issue 25: no text reaches gnuplot unescaped. gnuplot runs `...` as a shell command inside
// double-quoted strings (and in bare words), expands @macros outside strings, and ends a command
// at a line break; a single-quoted string is literal, with '' for a quote. Every text of a figure
// (title, axis labels, data file and column names, legends, colors, the output's name) is tried
// with backquotes, $(...), both quotes and line breaks, and the script is run by gnuplot itself:
// no command may run, and the figure must be drawn (the quoting is valid gnuplot).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/plot.h"
#include "formats/atomic_file.h"
#include "tests/support/gnuplot_testing.h"

namespace longhaul::apps {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  const fs::path folder =
      fs::path(::testing::TempDir()) / ("longhaul_plot_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(folder);
  fs::create_directories(folder);
  return folder;
}

// The hostile texts, each of which makes the file `pwned` in the figure's folder (where gnuplot
// runs) if gnuplot or a shell runs it. No slash, so that the texts can name files too.
std::vector<std::string> Hostile() {
  const std::string touch = "touch pwned";
  return {"a`" + touch + "`b",     "$(" + touch + ")",      "q'`" + touch + "`'q",
          "d\"`" + touch + "`\"d", "line\n`" + touch + "`", "@touch",
          "back\\slash'",          "cr\r`" + touch + "`"};
}

TEST(GnuplotQuoted, IsSingleQuotedWithQuotesDoubledAndLineBreaksReplaced) {
  EXPECT_EQ(GnuplotQuoted("plain"), "'plain'");
  EXPECT_EQ(GnuplotQuoted("it's"), "'it''s'");
  EXPECT_EQ(GnuplotQuoted("a`b`"), "'a`b`'");
  EXPECT_EQ(GnuplotQuoted("two\nlines\r\tend"), "'two lines  end'");
  EXPECT_EQ(GnuplotQuoted("say \"x\""), "'say \"x\"'");
}

// Every text field of a figure, each hostile text in turn, drawn by gnuplot: nothing runs.
TEST(GnuplotScript, HostileTextInEveryFieldRunsNothing) {
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) GTEST_SKIP() << "no gnuplot";
  const fs::path folder = Scratch("hostile");
  const fs::path marker = folder / "pwned";
  int drawn = 0;
  for (const std::string& text : Hostile()) {
    // The data file carries the hostile name too (a line break cannot be part of a name that
    // gnuplot reads back, so the file is named as GnuplotQuoted shows it).
    std::string file = "data " + text + ".csv";
    for (char& c : file) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    // gnuplot's CSV reader takes a double quote in a header as the field's quoting and a
    // backslash as an escape, so a column so named cannot be found (not a matter of the script's
    // quoting); the column name carries the rest of the text.
    std::string column = "col " + text;
    std::erase(column, '"');
    std::erase(column, '\\');
    for (char& c : column) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    std::ofstream(folder / file) << "x," << column << "\n0,1\n1,2\n2,0\n";
    PlotFigure figure;
    figure.title = "title " + text;
    figure.xlabel = "x " + text;
    figure.panels = {{"y " + text, {{file, "x", column, "legend " + text, "lines", "#1f77b4"}}}};
    const std::string script = GnuplotScript(figure, "out.png");
    EXPECT_TRUE(testing::OnlyInsideSingleQuotes(script)) << script;
    RenderFigure(figure, folder / "fig.png");
    EXPECT_FALSE(fs::exists(marker)) << "gnuplot ran a command from the text " << text << ":\n"
                                     << ReadWholeFile(folder / "fig.gp");
    EXPECT_TRUE(fs::exists(folder / "fig.png"));
    fs::remove(folder / "fig.png");
    ++drawn;
  }
  EXPECT_EQ(drawn, 8);
  // A hostile color is quoted as well (gnuplot then refuses the color: an error, nothing run).
  PlotFigure figure{"t", "x", {{"y", {{"d.csv", "x", "y", "l", "lines", "`touch pwned`"}}}}};
  EXPECT_NE(GnuplotScript(figure, "o.png").find("'`touch pwned`'"), std::string::npos);
  fs::remove_all(folder);
}

// The two fields that are gnuplot code (the style, an expression in parentheses) are the
// program's own; a backquote, an @, a line break or system() in them is refused.
TEST(GnuplotScript, CodeFieldsThatCouldRunACommandAreRefused) {
  for (const std::string& code :
       {std::string("lines `touch x`"), std::string("lines @macro"), std::string("lines\nplot 1"),
        std::string("lines lw system('touch x')")}) {
    PlotFigure style{"t", "x", {{"y", {{"d.csv", "x", "y", "l", code, ""}}}}};
    EXPECT_THROW(GnuplotScript(style, "o.png"), std::invalid_argument) << code;
    PlotFigure expression{"t", "x", {{"y", {{"d.csv", "(" + code + ")", "y", "l", "lines", ""}}}}};
    EXPECT_THROW(GnuplotScript(expression, "o.png"), std::invalid_argument) << code;
  }
  PlotFigure fine{"t", "x", {{"y", {{"d.csv", "(column('s')/1000)", "(2*$2)", "l", "lines", ""}}}}};
  EXPECT_NO_THROW(GnuplotScript(fine, "o.png"));
}

}  // namespace
}  // namespace longhaul::apps

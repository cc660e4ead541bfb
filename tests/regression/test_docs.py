"""The README's reference section stays in step with the code's keyword table."""
import re

from conftest import ROOT

STYLES = ROOT / "coupling" / "styles"


def keyword_names(source):
    """The names of a fix's keyword_table() in its source text."""
    table = source[source.index("keyword_table()"):source.index("return table;")]
    return re.findall(r'^\s*\{"([A-Za-z_]+)",', table, flags=re.M)


def reference_section(style):
    """The README's "Reference: `fix STYLE`" section, up to the next heading."""
    readme = (ROOT / "README.md").read_text()
    start = readme.index(f"## Reference: `fix {style}`")
    end = readme.find("\n## ", start + 1)
    return readme[start:end if end > 0 else None]


def assert_rows(keywords, section):
    missing = [k for k in keywords if f"| `{k}` |" not in section]
    assert not missing, f"keywords missing from README reference: {missing}"


def test_every_fluid_keyword_is_documented():
    keywords = keyword_names((STYLES / "fix_isph_fluid.cpp").read_text())
    assert len(keywords) > 10
    assert_rows(keywords, reference_section("isph/fluid"))


def test_every_terzaghi_keyword_and_output_is_documented():
    source = (STYLES / "fix_terzaghi_density.cpp").read_text()
    keywords = keyword_names(source)
    assert len(keywords) >= 7
    section = reference_section("terzaghi/density")
    assert_rows(keywords, section)
    # every global and per-atom output the fix declares has its row f_ID[k]
    enum = source[source.index("enum Global"):source.index("g_count")]
    globals_ = len(re.findall(r"\bg_\w+", enum))
    columns = int(re.search(r"int columns_ = (\d+);", (STYLES / "fix_terzaghi_density.h").read_text()).group(1))
    for kind, count in (("global", globals_), ("per-atom", columns)):
        for k in range(1, count + 1):
            assert f"| {kind} {k} |" in section, f"README: {kind} output {k} undocumented"


def test_every_porous_keyword_is_documented():
    keywords = keyword_names((STYLES / "fix_isph_porous.cpp").read_text())
    assert len(keywords) >= 5
    section = reference_section("isph/porous")
    assert_rows(keywords, section)
    # the synopsis names each keyword too
    synopsis = section[:section.index("| keyword |")]
    assert not [k for k in keywords if f"[{k} " not in synopsis]

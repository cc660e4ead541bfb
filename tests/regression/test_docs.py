"""The README's reference section stays in step with the code's keyword table."""
import re

from conftest import ROOT


def test_every_fluid_keyword_is_documented():
    source = (ROOT / "coupling" / "styles" / "fix_isph_fluid.cpp").read_text()
    table = source[source.index("keyword_table()"):source.index("return table;")]
    keywords = re.findall(r'^\s*\{"([a-z_]+)",', table, flags=re.M)
    assert len(keywords) > 10
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Reference: `fix isph/fluid`"):]
    missing = [k for k in keywords if f"| `{k}` |" not in section]
    assert not missing, f"keywords missing from README reference: {missing}"


def test_every_terzaghi_keyword_and_output_is_documented():
    source = (ROOT / "coupling" / "styles" / "fix_terzaghi_density.cpp").read_text()
    table = source[source.index("keyword_table()"):source.index("return table;")]
    keywords = re.findall(r'^\s*\{"([A-Za-z_]+)",', table, flags=re.M)
    assert len(keywords) >= 7
    readme = (ROOT / "README.md").read_text()
    start = readme.index("## Reference: `fix terzaghi/density`")
    end = readme.find("\n## ", start + 1)
    section = readme[start:end if end > 0 else None]
    missing = [k for k in keywords if f"| `{k}` |" not in section]
    assert not missing, f"keywords missing from README reference: {missing}"
    # every global and per-atom output the fix declares has its row f_ID[k]
    enum = source[source.index("enum Global"):source.index("g_count")]
    globals_ = len(re.findall(r"\bg_\w+", enum))
    columns = int(re.search(r"int columns_ = (\d+);", (ROOT / "coupling" / "styles" /
                            "fix_terzaghi_density.h").read_text()).group(1))
    for kind, count in (("global", globals_), ("per-atom", columns)):
        for k in range(1, count + 1):
            assert f"| {kind} {k} |" in section, f"README: {kind} output {k} undocumented"

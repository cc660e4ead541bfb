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

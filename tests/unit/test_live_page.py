"""The page's files obey the page's own Content-Security-Policy (default-src 'self'):
no inline style or script, and every file it links is one the server serves."""

from __future__ import annotations

import re

import pytest

from vel_gripper_live.web import PAGE_FILES, page_file

INDEX = page_file("index.html").decode()


def test_the_page_has_no_inline_style_or_script_which_its_csp_would_refuse():
    assert "<style" not in INDEX and " style=" not in INDEX
    assert not re.search(r"<script(?![^>]*\bsrc=)[^>]*>", INDEX)
    assert not re.search(r"\son[a-z]+\s*=", INDEX)  # no onclick= and the like


@pytest.mark.parametrize(
    "link", re.findall(r'(?:href|src)="([^"#:]+)"', INDEX), ids=lambda link: link
)
def test_every_linked_file_is_served(link):
    path = "/" + link.lstrip("./")
    assert path in PAGE_FILES, f"the page links {link!r}, which the server does not serve"
    name, kind = PAGE_FILES[path]
    assert page_file(name) and kind.split(";")[0] in ("text/css", "text/javascript", "text/html")

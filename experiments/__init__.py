"""The paper's experiments (figures 4-8): thin, declarative definitions on the public API.

Installed as the top-level package ``quadlaw_experiments``; the library never imports it.
"""

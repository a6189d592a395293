"""The baseline autonomy stack shipped with pytest-mass (see ``stack/README.md``).

Select it (the default) or your own with ``pytest --mass-stack module:attr``.
"""

from .baseline import BaselineConfig, BaselineStack

__all__ = ["BaselineConfig", "BaselineStack"]

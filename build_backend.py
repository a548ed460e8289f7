"""The build backend: setuptools' own, less its "Editable installation" notice.

The repository's folders are the subpackages of ``airhockey`` (pyproject's ``package-dir``; there is
no ``airhockey/`` folder), so an editable install cannot be a plain path entry: setuptools installs
a meta-path finder instead and says so with an ``InformationOnly`` warning on every
``pip install -e .``. That notice is setuptools' information, not a problem of the project; every
other setuptools warning still shows.
"""

import warnings

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403  (the PEP 517 and PEP 660 hooks)
from setuptools.warnings import InformationOnly


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Editable installation", category=InformationOnly)
        return _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)

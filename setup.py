"""The build hook that puts the course material into the wheel (the rest of the build is in pyproject.toml).

The tutorials, the lab's scripts, the example controllers and the exercises live once, in the
repository (docs/tutorials, docs/scripts, examples). ``build_py`` copies the files named by
``twolink.course.MATERIAL`` into the built package as ``twolink/_course/``, in the same layout,
so that ``twolink course export`` and ``twolink lab --script follow`` work from an installed
package; a source checkout reads them where they are. MANIFEST.in puts them in the sdist.
"""

import importlib.util
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def _course_module():
    # Loaded from its file: twolink's own dependencies are not installed while it builds.
    spec = importlib.util.spec_from_file_location("_twolink_course", HERE / "src" / "twolink" / "course.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class build_py_with_course(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return   # an editable install reads the material from the checkout
        course = _course_module()
        dest = Path(self.build_lib) / "twolink" / course.PACKAGED
        for rel in course.material(root=HERE):
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(HERE / rel, target)


setup(cmdclass={"build_py": build_py_with_course})

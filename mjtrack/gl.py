"""MuJoCo's OpenGL backend for offscreen rendering, chosen before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, when it is first imported, so the choice is made on importing
``mjtrack``: a user's ``MUJOCO_GL`` is kept; otherwise EGL when it offers a hardware device
(a GPU), else OSMesa, the software renderer. The probe asks libEGL for its devices through
ctypes, without creating a context, and takes about 10 ms.
"""

import ctypes
import os

EGL_EXTENSIONS = 0x3055
SOFTWARE_DEVICE = b"EGL_MESA_device_software"
MAX_DEVICES = 16
INSTALL_HINT = ("install Debian's libosmesa6 for software rendering (or an EGL-capable GPU "
                "driver), or set MUJOCO_GL to a backend that works here")


def egl_hardware_devices() -> int:
    """How many EGL devices are not Mesa's software device; 0 when libEGL is missing."""
    try:
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return 0
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    describe = egl.eglGetProcAddress(b"eglQueryDeviceStringEXT")
    if not query or not describe:
        return 0
    query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                             ctypes.POINTER(ctypes.c_int))(query)
    describe = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(describe)
    devices = (ctypes.c_void_p * MAX_DEVICES)()
    count = ctypes.c_int()
    if not query(MAX_DEVICES, devices, ctypes.byref(count)):
        return 0
    return sum(SOFTWARE_DEVICE not in (describe(devices[k], EGL_EXTENSIONS) or b"")
               for k in range(count.value))


def choose_backend(environ=os.environ) -> str:
    """Set ``MUJOCO_GL`` (and PyOpenGL's platform to match) when unset; return the backend."""
    if environ.get("MUJOCO_GL"):
        return environ["MUJOCO_GL"]
    backend = "egl" if egl_hardware_devices() else "osmesa"
    environ["MUJOCO_GL"] = backend
    environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend

"""Code generation: standalone monitor modules (`hprl.codegen.monitor_module`)."""

from .monitor_module import CodegenError, generate, write

__all__ = ["CodegenError", "generate", "write"]

# SPDX-License-Identifier: MIT
# Placeholder-free minimal form; the models helper extends this file.

"""Readers and writers of files indentdem exchanges with other tools."""

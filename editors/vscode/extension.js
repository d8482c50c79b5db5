// The policyc extension: starts `policyc lsp` for .pol files. All language intelligence lives
// in the server; this file only launches it and stops it with the editor.
"use strict";

const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration("policyc").get("serverPath", "policyc");
  const serverOptions = {
    run: { command, args: ["lsp"], transport: TransportKind.stdio },
    debug: { command, args: ["lsp"], transport: TransportKind.stdio },
  };
  const clientOptions = {
    // Definitions inside the standard library open a read-only copy on disk, so `file` is
    // the only scheme needed.
    documentSelector: [{ scheme: "file", language: "pol" }, { scheme: "untitled", language: "pol" }],
  };
  client = new LanguageClient("policyc", "policyc", serverOptions, clientOptions);
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };

// Sandbox/validation error markers for the Python editor.
//
// An error is a (line, message) pair. It is drawn as
//   - a line decoration (class `cm-lf-errorLine`) on the offending line,
//   - a marker in the line-number gutter (class `cm-lf-errorGutter`),
//   - a block widget right below the line with the message text
//     (class `cm-lf-errorMessage`, role="alert" so screen readers announce it).
// Errors follow their line while the user edits, and are removed by `clearErrors`
// (the caller re-validates and marks again).
//
// Block widgets must come from a StateField (not a view plugin), hence the field below.

import { StateEffect, StateField, RangeSet } from "@codemirror/state";
import { Decoration, EditorView, WidgetType, GutterMarker, gutterLineClass } from "@codemirror/view";

export const addErrorEffect = StateEffect.define({
  // value: {pos: number (start of the line), message: string}
  map: (value, mapping) => ({ ...value, pos: mapping.mapPos(value.pos, -1) }),
});
export const clearErrorsEffect = StateEffect.define();

class ErrorMessageWidget extends WidgetType {
  constructor(message, lineNumber) {
    super();
    this.message = message;
    this.lineNumber = lineNumber;
  }
  eq(other) {
    return other.message === this.message && other.lineNumber === this.lineNumber;
  }
  toDOM() {
    const el = document.createElement("div");
    el.className = "cm-lf-errorMessage";
    el.setAttribute("role", "alert");
    el.setAttribute("data-line", String(this.lineNumber));
    const label = document.createElement("span");
    label.className = "cm-lf-errorLabel";
    label.textContent = `Line ${this.lineNumber}: `;
    const text = document.createElement("span");
    text.className = "cm-lf-errorText";
    text.textContent = this.message;
    el.append(label, text);
    return el;
  }
  ignoreEvent() {
    return false;
  }
}

const errorLineDeco = Decoration.line({ class: "cm-lf-errorLine" });

const errorGutterMarker = new (class extends GutterMarker {
  get elementClass() {
    return "cm-lf-errorGutter";
  }
})();

// The raw list of errors ({pos, message}); decorations are derived from it so that
// line numbers in the widget labels stay right after edits.
export const errorField = StateField.define({
  create: () => [],
  update(errors, tr) {
    if (tr.docChanged) {
      errors = errors.map((e) => ({ ...e, pos: tr.changes.mapPos(e.pos, -1) }));
    }
    for (const effect of tr.effects) {
      if (effect.is(clearErrorsEffect)) errors = [];
      else if (effect.is(addErrorEffect)) errors = errors.concat([effect.value]);
    }
    return errors;
  },
  provide: (field) => [
    EditorView.decorations.compute([field], (state) => buildDecorations(state, state.field(field))),
    gutterLineClass.compute([field], (state) => {
      const starts = [...new Set(state.field(field).map((e) => state.doc.lineAt(e.pos).from))];
      starts.sort((a, b) => a - b);
      return RangeSet.of(starts.map((from) => errorGutterMarker.range(from)));
    }),
  ],
});

function buildDecorations(state, errors) {
  if (!errors.length) return Decoration.none;
  const ranges = [];
  const seenLines = new Set();
  for (const e of errors) {
    const line = state.doc.lineAt(e.pos);
    if (!seenLines.has(line.from)) {
      seenLines.add(line.from);
      ranges.push(errorLineDeco.range(line.from));
    }
    ranges.push(
      Decoration.widget({
        widget: new ErrorMessageWidget(e.message, line.number),
        block: true,
        side: 1,
      }).range(line.to),
    );
  }
  return Decoration.set(ranges, true);
}

export const errorTheme = EditorView.baseTheme({
  ".cm-lf-errorLine": { backgroundColor: "#fde2e1" },
  ".cm-lf-errorGutter": { backgroundColor: "#f5b5b2", color: "#7a1510", fontWeight: "bold" },
  ".cm-lf-errorMessage": {
    backgroundColor: "#fff4f3",
    borderLeft: "3px solid #c62828",
    color: "#7a1510",
    padding: "2px 8px",
    fontFamily: "system-ui, sans-serif",
    fontSize: "0.9em",
    whiteSpace: "pre-wrap",
  },
  ".cm-lf-errorLabel": { fontWeight: "bold" },
  "&dark .cm-lf-errorLine": { backgroundColor: "#4a1c1c" },
  "&dark .cm-lf-errorMessage": { backgroundColor: "#2d1414", color: "#ffb4ab" },
});

export function errorExtension() {
  return [errorField, errorTheme];
}

// Sortable tables: a click on a column heading sorts the rows by that column (numbers by value,
// empty cells last), a second click reverses the order.
(function () {
  "use strict";
  function sortBy(table, index, type, descending) {
    const body = table.tBodies[0];
    const rows = Array.from(body.rows);
    const key = (row) => row.cells[index].dataset.sort;
    rows.sort((a, b) => {
      const x = key(a), y = key(b);
      if (x === "" || y === "") return (x === "") - (y === "");
      const order = type === "number" ? Number(x) - Number(y) : x.localeCompare(y);
      return descending ? -order : order;
    });
    rows.forEach((row) => body.appendChild(row));
  }
  document.querySelectorAll("table.sortable").forEach((table) => {
    const heads = Array.from(table.tHead.rows[0].cells);
    heads.forEach((th, index) => {
      th.querySelector("button").addEventListener("click", () => {
        const descending = th.getAttribute("aria-sort") === "ascending";
        heads.forEach((h) => h.removeAttribute("aria-sort"));
        th.setAttribute("aria-sort", descending ? "descending" : "ascending");
        sortBy(table, index, th.dataset.type, descending);
      });
    });
  });
})();

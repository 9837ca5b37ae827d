<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="standard_pinch_closed preshape">
  <Digit3 iState="1" iVelocity="297" iStartTime="0" iSendTime="1224"/>
  <Digit4 iState="1" iVelocity="297" iStartTime="0" iSendTime="1080"/>
  <Digit5 iState="1" iVelocity="297" iStartTime="0" iSendTime="1104"/>
  <Digit6 iState="1" iVelocity="297" iStartTime="0" iSendTime="1296"/>
</Pregrasp>

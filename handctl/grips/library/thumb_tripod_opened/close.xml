<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="thumb_tripod_opened close">
  <Digit2 iState="1" iVelocity="297" iStartTime="0" iSendTime="1224"/>
  <Digit3 iState="1" iVelocity="297" iStartTime="0" iSendTime="1224"/>
</Pregrasp>
